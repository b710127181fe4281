"""The link-model interface and the compiled-code cache."""

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from flexarm.errors import ParameterError
from flexarm.params import SimSettings, plant_preset
from flexarm.plant import registry
from flexarm.plant.model import model_named, plant_vector, with_derived


def test_every_model_declares_the_interface():
    hooks = ("consts", "link", "deriv", "events", "reset", "input_jump", "measure",
             "initial_mode", "plant_array", "with_derived", "initial_state", "state_size",
             "state_names")
    kinds = {}
    for name in registry.BUILTIN:
        mod = model_named(name)
        missing = [h for h in hooks if not hasattr(mod, h)]
        assert not missing, (name, missing)
        assert mod.NAME == name
        assert len(mod.EVENTS) == mod.NEV == len(mod.EVENT_TOL)
        assert isinstance(mod.KIND, int) and 0 <= mod.KIND < registry.FIRST_EXTERNAL_KIND
        kinds[mod.KIND] = name
    assert kinds == {0: "lumped", 1: "integrator", 2: "beam"}  # the plant vectors as before


def test_unknown_plant_kind_is_refused_not_run_as_lumped():
    p = plant_vector(plant_preset("paper"))
    p[0] = 7.0
    with pytest.raises(ParameterError, match=r"kind slot p\[0\] = 7.0"):
        with_derived(p)


def test_unknown_link_model_name_is_refused():
    with pytest.raises(ParameterError, match="valid link models"):
        model_named("string")


def test_cache_is_keyed_by_source_under_numba_cache_dir(tmp_path):
    """With NUMBA_CACHE_DIR set, flexarm's code is cached under it, in a directory named by
    the hash of the function's file and every flexarm file it imports (so an edit cannot
    reuse stale machine code), and numba's own setting is left alone for other libraries."""
    code = textwrap.dedent("""
        import numba, sys
        from flexarm import _jit
        from flexarm.plant.lumped import slip_direction
        import numpy as np
        slip_direction(1.0, 0.0, np.zeros(30))
        path = slip_direction.stats.cache_path
        print(path)
        print(numba.config.CACHE_DIR)
        print(_jit.cache_dir() / _jit.file_key(slip_direction.py_func.__code__.co_filename))
    """)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    env.pop("FLEXARM_CACHE_DIR", None)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout.split("\n")
    path, numba_dir, key_dir = out[0], out[1], out[2]
    assert key_dir.startswith(str(tmp_path / "flexarm-numba" / "v2-numba"))
    assert path.startswith(key_dir)
    assert numba_dir == str(tmp_path)  # numba's own value, untouched by flexarm


def test_compiled_python_and_checking_paths_share_the_model():
    """One definition: the array forms the checking path calls are the hooks' wrappers."""
    from flexarm.plant import lumped
    from flexarm.plant.model import rhs

    p = plant_vector(plant_preset("paper", contact_ratio=0.8))
    x = np.array([0.1, 0.2, 0.05, -0.1, 0.08, 0.0])
    for contact in (0, 1):
        mode = np.array([contact, 1], dtype=np.int64)
        a = np.zeros(6)
        b = np.zeros(6)
        rhs(x, mode, 1.0, p, a)
        C = lumped.consts(p, 1.0)
        xt = tuple(x)
        b = np.array(lumped.deriv(xt, contact, 1, C, lumped.link(xt, contact, C)))
        np.testing.assert_array_equal(a, b)
    assert SimSettings().sample_time > 0


def test_generated_copies_import_absolutely_at_any_indent():
    from flexarm.kernel.codegen import absolute_imports

    text = "from .._jit import njit\nfrom . import _advance as plant\n    from ..x.y import z\n"
    out = absolute_imports(text, "flexarm.sim")
    assert out == ("from flexarm._jit import njit\nfrom flexarm.sim import _advance as plant\n"
                   "    from flexarm.x.y import z\n")


def test_builtin_models_need_no_entry_point_scan(monkeypatch):
    """Every run routes its plant vector to its model, and a study validates thousands of
    PlantParams: the built-in models are found without scanning the installed packages'
    entry points (≈ 10 ms a scan)."""
    from flexarm.plant.model import model_of

    def no_scan(group=None):
        raise AssertionError("entry points scanned")

    monkeypatch.setattr(registry, "entry_points", no_scan)
    for name in ("lumped", "beam"):
        plant = plant_preset("paper", contact_ratio=0.8, link_model=name)
        assert model_of(plant_vector(plant)).NAME == name
