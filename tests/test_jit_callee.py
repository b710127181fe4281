"""flexarm's ``njit``: a function only compiled code calls is compiled without numba's
Python and C wrappers; a call from Python goes to a twin compiled with them. Both give the
same numbers, and the functions Python calls in every run are entries (compiled once, with
their wrappers, for Python and compiled callers alike)."""

from __future__ import annotations

import os

import numba
import numpy as np
import pytest

from flexarm import _jit
from flexarm._numba_internals import CalleeDispatcher, index_path


def _clip_step(lam, alpha, a, b, lo, hi):  # eq. (24)'s shape, defined here: a fresh function
    lam = lam + alpha * (a - b)
    return min(max(lam, lo), hi)


def test_a_callee_runs_for_compiled_callers_and_from_python():
    f = _jit.njit(_clip_step)
    assert isinstance(f, CalleeDispatcher)

    @numba.njit
    def caller(x):
        return f(x, 0.5, 1.0, 0.2, 0.0, 1.0)

    assert caller(0.3) == pytest.approx(0.7, abs=0.0)  # compiled caller: the callee's code
    assert len(f.signatures) == 1
    assert "_python_twin" not in f.__dict__  # nothing compiled for Python yet
    assert f(0.3, 0.5, 1.0, 0.2, 0.0, 1.0) == caller(0.3)  # Python: the twin, same number
    assert f(0.9, 0.5, 1.0, 0.2, 0.0, 1.0) == 1.0  # clipped
    twin = f.python_twin
    assert twin is not f and not isinstance(twin, CalleeDispatcher)
    assert twin.py_func.__code__ is f.py_func.__code__
    assert len(f.signatures) == 1  # the Python call compiled the twin, not the callee


def test_the_twin_is_cached_apart_from_the_callee(tmp_path, monkeypatch):
    """numba's cache index does not record the wrapper options: the callee and its twin
    must have files of their own, or one would load the other's code."""
    from flexarm.estimation.fictitious_arm import update_contact_ratio

    assert isinstance(update_contact_ratio, CalleeDispatcher)
    assert update_contact_ratio(0.5, 0.01, 2.0, 1.0, 0.1, 0.95) == pytest.approx(0.51)
    twin = update_contact_ratio.python_twin
    assert index_path(twin) != index_path(update_contact_ratio)
    assert os.path.dirname(index_path(twin)) == os.path.dirname(index_path(update_contact_ratio))


def test_entries_keep_their_wrappers():
    """The kernels Python calls, which the batches also call, compile once for both."""
    from flexarm.plant import _advance
    from flexarm.sim import _lockstep, _loop

    for entry in (_loop.closed_loop, _loop.closed_loop_batch, _loop.closed_loop_batch_serial,
                  _lockstep.lockstep_batch, _lockstep.lockstep_batch_serial,
                  _advance.rest_jacobians):
        assert isinstance(entry, numba.core.registry.CPUDispatcher)
        assert not isinstance(entry, CalleeDispatcher), entry
    assert isinstance(_loop.run_variant, CalleeDispatcher)  # only compiled code calls it


def test_a_callee_taking_arrays_from_python():
    """Arrays and tuples through the twin, as the Python-side checks and tests pass them:
    the same bits as the callee's own code under a compiled caller."""
    from flexarm.io.scenario import load_scenario
    from flexarm.plant import lumped
    from flexarm.plant.model import plant_vector

    consts = lumped.consts
    assert isinstance(consts, CalleeDispatcher)

    @numba.njit
    def caller(p, u):
        return consts(p, u)

    p = plant_vector(load_scenario("paper-08").plant)
    np.testing.assert_array_equal(np.asarray(consts(p, 1.5)), np.asarray(caller(p, 1.5)))
    assert np.isfinite(np.asarray(consts(p, 1.5))).all()


def test_jit_disabled_gives_the_python_function(monkeypatch):
    monkeypatch.setattr(numba.core.config, "DISABLE_JIT", True)
    f = _jit.njit(_clip_step)
    assert f is _clip_step


def test_a_callee_rebuilt_by_numba_still_serves_python():
    """numba rebuilds a dispatcher from its function and options when it is unpickled in
    another process; the twin is then made from those options."""
    f = _jit.njit(_clip_step)
    g = CalleeDispatcher(f.py_func, locals={}, targetoptions=dict(f.targetoptions))
    assert "_njit_options" not in g.__dict__
    assert g(0.3, 0.5, 1.0, 0.2, 0.0, 1.0) == f(0.3, 0.5, 1.0, 0.2, 0.0, 1.0)


def test_a_callee_makes_no_machine_code_of_its_own():
    """A callee's code is linked into its callers, whose machine code holds it; its own
    library keeps only the module they link (CalleeLibrary), its twin numba's own."""
    from flexarm._numba_internals import CalleeLibrary, defines_functions

    f = _jit.njit(_clip_step)

    @numba.njit
    def caller(x):
        return f(x, 0.5, 1.0, 0.2, 0.0, 1.0)

    assert caller(0.3) == pytest.approx(0.7, abs=0.0)
    library = f.overloads[f.signatures[0]].library
    assert isinstance(library, CalleeLibrary)
    assert not defines_functions(library._final_module)  # nothing for the engine to compile
    linked = {fn.name for fn in library._get_module_for_linking().functions
              if not fn.is_declaration}
    assert linked
    caller_library = caller.overloads[caller.signatures[0]].library
    assert not isinstance(caller_library, CalleeLibrary)
    assert f(0.3, 0.5, 1.0, 0.2, 0.0, 1.0) == caller(0.3)
    twin = f.python_twin
    assert not isinstance(twin.overloads[twin.signatures[0]].library, CalleeLibrary)


_CACHED_MODULE = '''
from flexarm._jit import njit

@njit(cache=True)
def leaf(x):
    return x * x + 0.25

@njit(cache=True)
def middle(x):
    return leaf(x) - 1.0 / (1.0 + leaf(x))

@njit(cache=True, entry=True)
def first(x):
    return middle(x) + 1.0

@njit(cache=True, entry=True)
def second(x):
    return 2.0 * middle(x)
'''


def test_a_cached_callee_links_into_a_new_caller(tmp_path):
    """Process 1 compiles a caller, caching its callees; process 2 compiles another caller
    of them: the callees load from the cache (no compile) and link into it."""
    import subprocess
    import sys

    (tmp_path / "chain.py").write_text(_CACHED_MODULE)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), *sys.path])}
    script = ("import chain, sys; r = getattr(chain, sys.argv[1])(0.75); "
              "s = chain.middle.stats; "
              "print(r.hex(), sum(s.cache_hits.values()), sum(s.cache_misses.values()))")

    def run(name):
        out = subprocess.run([sys.executable, "-c", script, name], env=env, cwd=tmp_path,
                             capture_output=True, text=True, check=True).stdout.split()
        return float.fromhex(out[0]), [int(n) for n in out[1:]]

    middle = 0.75 * 0.75 + 0.25 - 1.0 / (1.0 + 0.75 * 0.75 + 0.25)
    first, stats = run("first")
    assert first == middle + 1.0
    assert stats == [0, 1]  # middle compiled (a cache miss) in process 1
    second, stats = run("second")
    assert second == 2.0 * middle
    assert stats == [1, 0]  # middle loaded from the cache, not compiled, in process 2
