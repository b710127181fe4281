"""The compiled engine's functions take named records, not long positional lists
(docs/architecture.md, "Named data"): no compiled function in ``flexarm.sim`` has more
than 8 positional parameters, and a record built in Python has the types the same record
built in compiled code has (one compilation of the single-run loop serves a run and a
batch)."""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
from pathlib import Path

from numba.core.registry import CPUDispatcher

import flexarm.sim
from flexarm.io.scenario import load_scenario
from flexarm.sim.batch import simulate_batch
from flexarm.sim.compile_cache import _kernel_entry
from flexarm.sim.engine import simulate

SIM = Path(flexarm.sim.__file__).parent
MAX_POSITIONAL = 8


def _compiled_in_source(source: str) -> dict[str, int]:
    """{name: positional parameters} of the functions a module's source compiles: those
    decorated with ``njit``/``jit`` (called or not) and those passed to a call of one,
    ``njit(...)(fn)``."""
    tree = ast.parse(source)

    def is_jit(node) -> bool:
        f = node.func if isinstance(node, ast.Call) else node
        return isinstance(f, (ast.Name, ast.Attribute)) and \
            (f.id if isinstance(f, ast.Name) else f.attr) in ("njit", "jit")

    wrapped = {a.id for node in ast.walk(tree)
               if isinstance(node, ast.Call) and isinstance(node.func, ast.Call)
               and is_jit(node.func) for a in node.args if isinstance(a, ast.Name)}
    out = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef) and (
                node.name in wrapped or any(is_jit(d) for d in node.decorator_list)):
            out[node.name] = len(node.args.posonlyargs) + len(node.args.args)
    return out


def test_the_counter_sees_decorated_and_wrapped_functions():
    """The source check can fail: it finds a long decorated and a long wrapped function."""
    src = ("@njit(cache=True)\ndef a(p1, p2, p3, p4, p5, p6, p7, p8, p9):\n    pass\n"
           "def b(p1, p2, p3, p4, p5, p6, p7, p8, p9, p10):\n    pass\n"
           "c = njit(cache=True, lane_loop=True)(b)\n"
           "def d(p1, p2, p3, p4, p5, p6, p7, p8, p9):\n    pass\n")
    assert _compiled_in_source(src) == {"a": 9, "b": 10}


def test_no_compiled_function_in_sim_takes_more_than_8_positional_parameters():
    too_long = {}
    for path in sorted(SIM.glob("*.py")):
        for name, n in _compiled_in_source(path.read_text()).items():
            if n > MAX_POSITIONAL:
                too_long[f"{path.name}:{name}"] = n
    assert too_long == {}, "give these records (flexarm.sim.records) instead"


def test_no_compiled_object_of_sim_takes_more_than_8_positional_parameters():
    """The same on the imported modules: every dispatcher a module of flexarm.sim holds,
    conditional and generated definitions included."""
    seen, too_long = 0, {}
    for info in pkgutil.iter_modules(flexarm.sim.__path__, "flexarm.sim."):
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if isinstance(obj, CPUDispatcher) and obj.py_func.__module__ == module.__name__:
                seen += 1
                n = sum(p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)
                        for p in inspect.signature(obj.py_func).parameters.values())
                if n > MAX_POSITIONAL:
                    too_long[f"{module.__name__}.{name}"] = n
    assert seen > 20  # the check looked at the engine
    assert too_long == {}


def test_a_run_and_a_batch_share_one_compilation_of_the_loop():
    """A record made in Python (simulate) and the same record made in compiled code (a
    batch's variant) have one numba type: closed_loop has one signature after both."""
    s = load_scenario("paper-08")
    controller = s.controller
    short = s.sim.model_copy(update={"duration": 0.01})
    simulate(s.plant, controller, short)
    simulate_batch([s.plant, s.plant], controller, short, kernel="reference")
    simulate_batch([s.plant], controller, short, kernel="reference", parallel=False)
    closed_loop = _kernel_entry(s.plant, controller, batch=False)
    assert len(closed_loop.signatures) == 1, closed_loop.signatures
