"""numba's ``njit`` with a compilation cache that cannot go stale, and is not thrown away.

numba keys its on-disk cache on the source file of each function only, so a change in
a function it calls from another module would silently reuse old machine code. flexarm
therefore caches the functions of each of its files (and of the loops it generates,
:mod:`flexarm.sim._codegen`) under a key of that file and every flexarm file it imports,
transitively (:func:`file_key`): an edit recompiles what can read the edited file, and
nothing else; an unchanged package never compiles twice.

The base directory is ``NUMBA_CACHE_DIR`` when set, else ``FLEXARM_CACHE_DIR``, else
``~/.cache/flexarm`` (``$XDG_CACHE_HOME/flexarm``); below it ``flexarm-numba/v2-numba<ver>/
<key>/``. Only flexarm's files are redirected (a cache locator that claims them): other
libraries' numba caches stay where numba puts them — except a user's compiled controller
(:func:`claim_module_caches`): flexarm compiles it into its own kernels, for flexarm's own
numba types, so its key covers flexarm's loop templates too. The numba internals this
needs are in :mod:`flexarm._numba_internals`; what compiling costs: ``docs/compiling.md``.
"""

from __future__ import annotations

import hashlib
import os
from functools import cache, lru_cache
from pathlib import Path
from types import ModuleType

import numba
from numba import prange  # noqa: F401  (re-exported)

from . import _numba_internals as internals
from ._atomic import atomic_write

PACKAGE_ROOT = Path(__file__).resolve().parent

class _InlineInLanes:
    """The marker ``njit(inline=INLINE_IN_LANES)``: see :data:`INLINE_IN_LANES`."""

    def __repr__(self) -> str:
        return "INLINE_IN_LANES"


#: ``njit(..., inline=INLINE_IN_LANES)``: the function's IR is inlined into the lockstep
#: kernel's lane loops (``njit(..., lane_loop=True)``: the loops over a block's lanes that
#: LLVM vectorises, :mod:`flexarm.sim._lockstep` and
#: :func:`flexarm.plant._advance.substep_lanes`; callees of callees too, as their bodies
#: join the loop's IR), which need their callees' bodies so that the loop holds no call;
#: everywhere else it is compiled once and called.
#:
#: IR inlining costs numba's front end most of a kernel's compile time (each inlined body
#: is typed again at every call site); the single-run kernel calls compiled functions,
#: each compiled and cached once. The two halves of a sample (:mod:`flexarm.sim._sample`)
#: are compiled without reference counting for a model of plain floats, and so are the
#: helpers they call (``tick_apply``, the metrics: they allocate nothing): called with
#: counting, they would count references on every array they are passed, a sixth of the
#: run (docs/compiling.md). Only the smallest (sensing, saturation, the log row) are
#: ``inline="always"``: numba copies an inlined function's IR block by block, each copy
#: with the whole scope, so a large inlined body costs seconds.
INLINE_IN_LANES = _InlineInLanes()


def njit(fn=None, /, *, entry: bool = False, lane_loop: bool = False, **options):
    """numba's ``njit`` for flexarm's compiled functions: ``@njit(cache=True, ...)``.

    A function is compiled for compiled callers only, unless ``entry=True``: without the
    two wrappers numba builds around every function it compiles, for calls from Python and
    from C. Those wrappers (unboxing every argument) cost about a quarter of a kernel's
    cold compile, and a callee's are never used. A call from Python still works: it goes
    to a twin compiled with its wrappers on first use
    (:class:`flexarm._numba_internals.CalleeDispatcher`), so only the functions Python
    calls in every run, and compiled code calls too, are worth marking ``entry``: a kernel
    (``closed_loop``, which the batches also call) compiles once for both.

    ``inline=INLINE_IN_LANES`` marks a function for the lane loops (:data:`INLINE_IN_LANES`),
    ``lane_loop=True`` makes the function one (its pipeline inlines the marked functions:
    :class:`flexarm._numba_internals.LaneLoopCompiler`).
    """
    if fn is not None:
        return njit(entry=entry, lane_loop=lane_loop, **options)(fn)
    if options.get("inline") is INLINE_IN_LANES:
        options = {k: v for k, v in options.items() if k != "inline"}
        for_lanes = True
    else:
        for_lanes = False
    if lane_loop:
        options["pipeline_class"] = internals.LaneLoopCompiler

    def decorate(f):
        if for_lanes:
            internals.LANE_INLINED.add(f)
        return numba.njit(**options)(f) if entry else internals.callee(f, options)

    return decorate


@lru_cache(maxsize=1)
def source_hash() -> str:
    """Hash of numba's version and every source file of the package: the code that ran (a
    study's manifest, a Dask worker's check). Compiled code is keyed finer
    (:func:`file_key`)."""
    h = hashlib.sha256(numba.__version__.encode())
    for path in sorted(PACKAGE_ROOT.rglob("*.py")):
        h.update(path.relative_to(PACKAGE_ROOT).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def cache_base() -> Path:
    """The base directory in force (see the module docstring)."""
    base = os.environ.get("NUMBA_CACHE_DIR") or os.environ.get("FLEXARM_CACHE_DIR")
    if not base:
        xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"),
                                                                ".cache")
        base = os.path.join(xdg, "flexarm")
    return Path(base)


#: the cache layout's version: a directory of another layout under ``flexarm-numba`` is an
#: earlier flexarm's, pruned (:func:`prune_old_caches`)
LAYOUT = "v2"


def cache_dir() -> Path:
    """Where flexarm's compiled code is cached: ``<base>/flexarm-numba/v2-numba<version>``,
    each source file's functions in a directory of their own below it (:func:`file_key`)."""
    return cache_base() / "flexarm-numba" / f"{LAYOUT}-numba{numba.__version__}"


def generated_dir() -> Path:
    """Where the generated loop modules (:mod:`flexarm.sim._codegen`) are written (their
    names hash their text; their compiled code is keyed like any file's)."""
    return cache_dir() / "generated"


# ---- what a compiled function can read: its file and the files it imports, transitively
def _module_file(name: str) -> Path | None:
    """The file of module ``name`` when it is flexarm's or a generated one, else None."""
    parts = name.split(".")
    if parts[0] == "flexarm":
        base = PACKAGE_ROOT.joinpath(*parts[1:])
    elif len(parts) == 1 and name.startswith("_flexarm_"):
        base = generated_dir() / name
    else:
        return None
    if base.with_suffix(".py").is_file():
        return base.with_suffix(".py")
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    return None


def _package_of(path: Path) -> list[str]:
    if path.is_relative_to(PACKAGE_ROOT):
        rel = path.relative_to(PACKAGE_ROOT).with_suffix("").parts
        parts = ["flexarm", *rel]
        return parts[:-1]  # a module's package, and a package's own for its __init__
    return []


#: the module names each file imports at module level, by (its text's hash, its package):
#: parsed once, kept beside the compiled code (every process that compiles or loads a
#: kernel needs the closures; parsing ~150 files cost ~0.3 s at each start)
_IMPORT_NAMES: dict[str, list[str]] | None = None
_IMPORT_NAMES_DIRTY = False


def _import_names_file() -> Path:
    return cache_dir() / "import-names.json"


def _load_import_names() -> dict[str, list[str]]:
    global _IMPORT_NAMES
    if _IMPORT_NAMES is None:
        import json

        try:
            data = json.loads(_import_names_file().read_text(encoding="utf-8"))
            ok = isinstance(data, dict) and all(
                isinstance(v, list) and all(isinstance(x, str) for x in v)
                for v in data.values())
            _IMPORT_NAMES = data if ok else {}
        except (OSError, ValueError):
            _IMPORT_NAMES = {}
    return _IMPORT_NAMES


def _save_import_names() -> None:
    """Write the parsed import names whole (a temp file renamed), when any are new; a
    cache that cannot be written only costs the parsing next time."""
    global _IMPORT_NAMES_DIRTY
    if not _IMPORT_NAMES_DIRTY or _IMPORT_NAMES is None:
        return
    import json

    target = _import_names_file()
    text = json.dumps(_IMPORT_NAMES)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(target, lambda tmp: tmp.write_text(text, encoding="utf-8"))
        _IMPORT_NAMES_DIRTY = False
    except OSError:
        pass


def _imports(path: Path) -> list[Path]:
    """The flexarm (and generated) files that ``path``'s module-level statements import.

    Only module-level imports count: a compiled function reads its module's globals, which
    only those bind (an import inside a Python function is that function's business). For
    ``from M import name`` the module M counts, and M.name when it is a module. The names
    are parsed once per text (:data:`_IMPORT_NAMES`), the files resolved every time."""
    global _IMPORT_NAMES_DIRTY
    data = path.read_bytes()
    package = _package_of(path)
    key = hashlib.sha256(data).hexdigest()[:32] + ":" + ".".join(package)
    memo = _load_import_names()
    names = memo.get(key)
    if names is None:
        names = memo[key] = _parse_import_names(data, package)
        _IMPORT_NAMES_DIRTY = True
    found = []
    for name in names:
        f = _module_file(name)
        if f is not None and f != path:
            found.append(f)
    return found


def _parse_import_names(data: bytes, package: list[str]) -> list[str]:
    import ast

    tree = ast.parse(data)
    names: list[str] = []

    def visit(stmts):
        for node in stmts:
            if isinstance(node, ast.Import):
                names.extend(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package[: len(package) - (node.level - 1)]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                names.append(mod)
                names.extend(f"{mod}.{a.name}" for a in node.names)
            elif isinstance(node, (ast.If, ast.Try)):  # module-level blocks
                visit(node.body)
                visit(getattr(node, "orelse", []))
                for h in getattr(node, "handlers", []):
                    visit(h.body)
                visit(getattr(node, "finalbody", []))

    visit(tree.body)
    return names


_CLOSURES: dict[Path, frozenset[Path]] = {}


def import_closure(path: Path) -> frozenset[Path]:
    """``path`` and every flexarm (or generated) file it imports, transitively."""
    path = Path(path).resolve()
    if path in _CLOSURES:
        return _CLOSURES[path]
    seen = {path}
    todo = [path]
    while todo:
        for f in _imports(todo.pop()):
            f = f.resolve()
            if f not in seen:
                seen.add(f)
                todo.append(f)
    _save_import_names()
    _CLOSURES[path] = frozenset(seen)
    return _CLOSURES[path]


@cache
def file_key(py_file: str) -> str:
    """The cache key of the functions of ``py_file``: a hash of numba's version and of the
    text of every file in its :func:`import_closure` (for a user's file that flexarm
    compiles into its kernels, :func:`claim_module_caches`, also the loop templates'
    closures: they compile it with their own types). Editing a file changes the key of the
    files that import it, directly or not, and of no other."""
    path = Path(py_file).resolve()
    files = set(import_closure(path))
    if path in _CLAIMED:
        for template in ("sim/_loop.py", "sim/_lockstep.py"):
            files |= import_closure(PACKAGE_ROOT / template)
    h = hashlib.sha256(numba.__version__.encode())
    for f in sorted(files):
        h.update(str(f).encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


#: files outside the package whose numba caches flexarm owns (:func:`claim_module_caches`)
_CLAIMED: set[Path] = set()


def _resolved(py_file: str) -> Path | None:
    try:
        return Path(py_file).resolve()
    except OSError:  # pragma: no cover - unreadable path
        return None


def _is_flexarm_file(py_file: str) -> bool:
    path = _resolved(py_file)
    if path is None:  # pragma: no cover
        return False
    return (path.is_relative_to(PACKAGE_ROOT) or path.is_relative_to(generated_dir())
            or path in _CLAIMED)


def claim_module_caches(module: ModuleType) -> list[str]:
    """Move the on-disk caches of the numba functions in ``module``'s namespace that live
    outside flexarm (a user's controller step and what it imports) under :func:`cache_dir`.

    flexarm's kernels call such a step with flexarm's own numba types (the lockstep
    kernel's lane views, :mod:`flexarm.kernel.lanerow`); numba would key the step's cache on
    the user's file alone, so after a flexarm upgrade it would load an index that pickles
    types which have changed or gone — an ``AttributeError`` deep in numba, or machine
    code for an old memory layout. Under the source-hash directory a changed flexarm gets
    a fresh cache. Functions compiled without ``cache=True`` are left alone. Returns the
    qualified names of the functions whose caches were moved."""
    moved = []
    for obj in list(vars(module).values()):
        py_func = getattr(obj, "py_func", None)
        cache = getattr(obj, "_cache", None)
        if (py_func is None or not hasattr(obj, "enable_caching")
                or type(cache).__name__ != "FunctionCache"):
            continue  # not a numba dispatcher, or one that does not cache
        py_file = py_func.__code__.co_filename
        path = _resolved(py_file)
        if path is None or path.is_relative_to(PACKAGE_ROOT):
            continue
        if not Path(cache.cache_path).is_relative_to(cache_dir()):
            _CLAIMED.add(path)
            obj.enable_caching()  # a new FunctionCache: its locator is now ours
        moved.append(f"{py_func.__module__}.{py_func.__qualname__}")
    return moved


class FlexarmCacheLocator(*internals.locator_bases()):
    """numba cache locator for flexarm's files: under :func:`cache_dir`, nothing else."""

    def __init__(self, py_func, py_file):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        key_dir = cache_dir() / file_key(py_file)
        _mark_used(key_dir)
        self._cache_path = str(key_dir / self.get_suitable_cache_subpath(py_file))

    def get_cache_path(self):
        return self._cache_path

    @classmethod
    def from_function(cls, py_func, py_file):
        if not _is_flexarm_file(py_file):
            return None
        return super().from_function(py_func, py_file)


internals.register_locator(FlexarmCacheLocator)


# ---- pruning: directories of other layouts (earlier flexarm versions), and keys unused
#: a key directory not used for this long is removed (another install may still use one)
PRUNE_AFTER_DAYS = 30
_USED: set[Path] = set()
_PRUNED = False


def _mark_used(key_dir: Path) -> None:
    """Record (once per process) that ``key_dir`` is in use: its ``.used`` stamp is touched."""
    if key_dir in _USED:
        return
    _USED.add(key_dir)
    try:
        key_dir.mkdir(parents=True, exist_ok=True)
        (key_dir / ".used").touch()
    except OSError:  # pragma: no cover - a read-only cache
        pass


def prune_old_caches(now: float | None = None) -> list[Path]:
    """Remove cache directories of other layouts under ``<base>/flexarm-numba`` (an earlier
    flexarm's, keyed by a hash of all its sources: ``flexarm-numba/<16 hex digits>``) and,
    in this layout, key directories (of any numba version) unused for
    :data:`PRUNE_AFTER_DAYS` days. Returns what was removed; errors are ignored (another
    process may be pruning too)."""
    import re
    import shutil
    import time

    now = time.time() if now is None else now
    root = cache_base() / "flexarm-numba"
    removed: list[Path] = []
    if not root.is_dir():
        return removed
    old = now - PRUNE_AFTER_DAYS * 86400.0
    for d in root.iterdir():
        if not d.is_dir():
            continue
        if re.fullmatch(r"[0-9a-f]{16}", d.name):  # the layout before v2
            shutil.rmtree(d, ignore_errors=True)
            removed.append(d)
        elif d.name.startswith(f"{LAYOUT}-numba"):
            for key in d.iterdir():
                if not re.fullmatch(r"[0-9a-f]{16}", key.name) or key in _USED:
                    continue
                stamp = key / ".used"
                try:
                    last = stamp.stat().st_mtime if stamp.exists() else key.stat().st_mtime
                except OSError:
                    continue
                if last < old:
                    shutil.rmtree(key, ignore_errors=True)
                    removed.append(key)
    return removed


def compiled_or_cached(dispatcher) -> bool:
    """True when calling ``dispatcher`` compiles nothing: it is compiled in this process
    already, or numba's index file of its disk cache exists (the index is written beside
    each cached function, under :func:`cache_dir`)."""
    return bool(dispatcher.signatures) or os.path.exists(internals.index_path(dispatcher))


def cache_lock(name: str):
    """The lock file ``name`` in the cache directory (:func:`cache_dir`), shared by every
    process that uses the same cache (a ``filelock.FileLock``; OSError when the directory
    cannot take it)."""
    from filelock import FileLock

    (cache_dir() / "locks").mkdir(parents=True, exist_ok=True)
    return FileLock(str(cache_dir() / "locks" / f"{name}.lock"))


def compile_shared(dispatcher, sig: tuple, before=None) -> None:
    """``dispatcher.compile(sig)`` under a lock file shared by every process that uses the
    same cache (:func:`cache_dir`): processes that start together on a cold cache compile
    it once, the others wait and load it. ``before`` is called under the lock first, unless
    another process has cached the dispatcher meanwhile. A cache directory that cannot take
    a lock file only loses the sharing."""
    global _PRUNED
    if not _PRUNED:  # a process that compiles anything tidies the cache once
        _PRUNED = True
        prune_old_caches()

    try:
        with cache_lock(f"{dispatcher.py_func.__module__}.{dispatcher.py_func.__qualname__}"):
            if before is not None and not compiled_or_cached(dispatcher):
                before()
            dispatcher.compile(sig)
    except OSError:  # pragma: no cover - a read-only cache: compile unshared
        dispatcher.compile(sig)


def call_compiled(dispatcher, *args, before=None):
    """``dispatcher(*args)``, its first compilation in this process done under a lock file
    shared by every process that uses the same cache (:func:`compile_shared`).

    A kernel takes seconds to a minute to compile; processes that start together on a cold
    cache (a Dask cluster, the tuner's workers, parallel CLI runs, pytest-xdist) would each
    compile the same kernel. Under the lock the first compiles and writes the cache, the
    others then load it. Only the compilation is serialised, not the run: the kernel is
    compiled for the arguments' types (``numba.typeof``, the types the call itself resolves)
    and then called outside the lock.

    ``before``: called under the lock before the dispatcher compiles, unless another
    process has cached it meanwhile (the single run waits there for the helper that
    compiled the plant's part: :mod:`flexarm.sim.compile_ahead`)."""
    if not dispatcher.signatures:
        compile_shared(dispatcher, tuple(numba.typeof(a) for a in args), before)
    return dispatcher(*args)
