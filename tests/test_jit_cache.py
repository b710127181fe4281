"""flexarm's numba caches live under a directory named by the hash of its sources, and so do
the caches of a user's controller that flexarm compiles into its kernels
(:func:`flexarm._jit.claim_module_caches`): a stale cache of that user's file — here made
unreadable by hand, as an index pickling a flexarm type that has since changed is — is
never read."""

import importlib.util
import sys
from pathlib import Path

import pytest

from flexarm._jit import cache_dir, claim_module_caches

SOURCE = '''
from numba import njit


@njit(cache=True)
def cached_step(x):
    return x + 1.0


@njit
def uncached_step(x):
    return x + 2.0
'''


def _import(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture
def user_module(tmp_path):
    """A user's module, its numba cache index in its own ``__pycache__`` made unreadable."""
    path = tmp_path / "user_steps.py"
    path.write_text(SOURCE)
    first = _import(path, "user_steps_first")
    assert first.cached_step(1.0) == 2.0  # compiled, its index written beside the file
    (index,) = (tmp_path / "__pycache__").glob("*cached_step*.nbi")
    index.write_bytes(b"not a pickle")
    yield path
    for name in ("user_steps_first", "user_steps_plain", "user_steps_claimed"):
        sys.modules.pop(name, None)


def test_a_stale_user_cache_is_read_without_the_claim(user_module):
    plain = _import(user_module, "user_steps_plain")
    with pytest.raises(Exception):  # noqa: B017  (whatever numba raises on a bad index)
        plain.cached_step(1.0)


def test_claimed_caches_move_under_the_source_hash_directory(user_module):
    claimed = _import(user_module, "user_steps_claimed")
    moved = claim_module_caches(claimed)
    assert moved == ["user_steps_claimed.cached_step"]  # not the uncached one
    assert Path(claimed.cached_step.stats.cache_path).is_relative_to(cache_dir())
    assert claimed.cached_step(1.0) == 2.0  # the stale index beside the file is not read
    assert claimed.uncached_step(1.0) == 3.0
    assert claim_module_caches(claimed) == moved  # claiming again changes nothing


def test_first_compilation_waits_for_the_lock_of_another_process(tmp_path, monkeypatch):
    """:func:`flexarm._jit.call_compiled`: while another process holds a kernel's compile
    lock, the call waits; then it compiles (or loads) and returns the kernel's result."""
    import threading
    import time

    from filelock import FileLock
    from numba import njit

    from flexarm._jit import call_compiled

    monkeypatch.setenv("FLEXARM_CACHE_DIR", str(tmp_path / "cache"))

    @njit
    def kernel(x):
        return 2.0 * x

    name = f"{kernel.py_func.__module__}.{kernel.py_func.__qualname__}"
    (cache_dir() / "locks").mkdir(parents=True)
    held = FileLock(str(cache_dir() / "locks" / f"{name}.lock"))
    held.acquire()
    out = []
    caller = threading.Thread(target=lambda: out.append(call_compiled(kernel, 1.5)))
    caller.start()
    time.sleep(1.0)
    assert out == [] and not kernel.signatures  # waiting, nothing compiled
    held.release()
    caller.join(timeout=120)
    assert out == [3.0] and len(kernel.signatures) == 1
    assert call_compiled(kernel, 2.0) == 4.0  # compiled: straight through


def test_prune_removes_old_layouts_and_unused_keys(tmp_path, monkeypatch):
    """An earlier flexarm's cache (keyed by a hash of all its sources) is removed; in this
    layout, a key unused for PRUNE_AFTER_DAYS goes, a recent one stays."""
    import os
    import time

    from flexarm import _jit

    monkeypatch.setenv("FLEXARM_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    root = tmp_path / "flexarm-numba"
    old_layout = root / "0123456789abcdef"
    (old_layout / "generated").mkdir(parents=True)
    stale, fresh = cache_dir() / "aaaaaaaaaaaaaaaa", cache_dir() / "bbbbbbbbbbbbbbbb"
    for d in (stale, fresh):
        d.mkdir(parents=True)
        (d / ".used").touch()
    now = time.time()
    long_ago = now - (_jit.PRUNE_AFTER_DAYS + 1) * 86400
    os.utime(stale / ".used", (long_ago, long_ago))
    removed = _jit.prune_old_caches(now)
    assert sorted(removed) == sorted([old_layout, stale])
    assert not old_layout.exists() and not stale.exists() and fresh.is_dir()
    assert (cache_dir() / "locks").parent.is_dir()  # this layout's directory itself stays


def test_import_names_are_parsed_once_per_text_and_follow_an_edit(tmp_path, monkeypatch):
    """The closures' import names are kept beside the compiled code, keyed by each file's
    text: a second process parses nothing; an edited file is parsed again."""
    from flexarm import _jit

    monkeypatch.setenv("FLEXARM_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(_jit, "_IMPORT_NAMES", None)
    monkeypatch.setattr(_jit, "_CLOSURES", {})
    user = tmp_path / "user_model.py"
    user.write_text("from flexarm.sim import _loop\n")
    first = _jit.import_closure(user)
    assert _jit.PACKAGE_ROOT / "sim" / "_loop.py" in first and len(first) > 5
    assert _jit._import_names_file().is_file()

    def no_parsing(*args):
        raise AssertionError("parsed again")

    # a new process: the names come from the file, the same closure
    monkeypatch.setattr(_jit, "_IMPORT_NAMES", None)
    monkeypatch.setattr(_jit, "_CLOSURES", {})
    monkeypatch.setattr(_jit, "_parse_import_names", no_parsing)
    assert _jit.import_closure(user) == first
    # an edit: that file (only) is parsed again, and its closure follows it
    user.write_text("import numpy\n")
    monkeypatch.setattr(_jit, "_CLOSURES", {})
    parsed = []
    monkeypatch.setattr(_jit, "_parse_import_names",
                        lambda data, pkg: parsed.append(data) or ["numpy"])
    assert _jit.import_closure(user) == frozenset({user.resolve()})
    assert parsed == [b"import numpy\n"]
