"""The parts of numba that are not its public API and that flexarm uses: all of them here.

numba documents ``njit`` and its options, ``overload``, ``numba.core.event`` and the
dispatcher's ``stats``; flexarm needs four things beyond that:

* a **cache locator** (``numba.core.caching._CacheLocator`` and
  ``_SourceFileBackedLocatorMixin``, registered in ``CacheImpl._locator_classes``), to put
  flexarm's compiled code under a directory keyed by what it reads (:mod:`flexarm._jit`);
* the **index file** of a dispatcher's cache (``dispatcher._cache._cache_file._index_path``),
  to tell whether a kernel is cached without compiling it
  (:mod:`flexarm.sim.compile_cache`);
* ``numba.np.unsafe.ndarray.to_fixed_tuple``, an array as a tuple of scalars (the state in
  registers, :mod:`flexarm.plant._advance`);
* the ``_nrt`` option of ``njit``, to compile the lockstep sample loop without reference
  counting (:mod:`flexarm.sim._lockstep`);
* the ``no_cpython_wrapper`` and ``no_cfunc_wrapper`` options of ``njit`` and a subclass of
  numba's CPU dispatcher (``numba.core.registry.CPUDispatcher``) that sends calls from
  Python to a twin compiled with its wrappers (:func:`callee`): a function only compiled
  code calls is compiled without the two wrappers numba builds for calls from Python and C
  — a quarter of a kernel's cold compile (:mod:`flexarm._jit`);
* a **code library for callees** (:class:`CalleeLibrary`, a subclass of
  ``numba.core.codegen.JITCodeLibrary``, set by :class:`CalleeCompiler`, a subclass of
  ``numba.core.compiler.Compiler``): numba makes machine code of every function's module
  with all its callees linked in, so a function three calls deep is compiled to machine
  code four times; a callee's module is only ever linked into its callers, so it skips
  its own (its callers' machine code holds it);
* a **compiler pipeline for the lane loops** (:class:`LaneLoopCompiler`: numba's nopython
  pipeline, ``numba.core.compiler.DefaultPassBuilder``, with its inlining pass
  ``numba.core.untyped_passes.InlineInlinables`` subclassed): the lockstep kernel's lane
  loops take in the IR of the functions marked for them (:data:`LANE_INLINED`), and no
  other function looks at those at all. numba's own way, an inlining cost model, builds
  the callee's IR at every call site of every function before asking the model — seconds
  of every kernel's compile, for calls it then leaves alone.

:func:`check` tests each against the installed numba and raises one error naming what
moved; ``tests/test_numba_internals.py`` calls it, so a numba release that changes one
fails the suite loudly, by name, before anything else does. ``pyproject.toml`` pins numba
to the releases this was tested with (see ``docs/compiling.md`` for moving the bound).
"""

from __future__ import annotations

import types

import llvmlite.binding as llvm
import numba
from numba.core import caching
from numba.core.codegen import JITCodeLibrary
from numba.core.compiler import Compiler, DefaultPassBuilder
from numba.core.compiler_machinery import register_pass
from numba.core.ir_utils import resolve_func_from_module
from numba.core.registry import CPUDispatcher
from numba.core.untyped_passes import InlineInlinables

#: name -> what flexarm uses it for (the test's and the error's words)
INTERNALS = {
    "numba.core.caching._CacheLocator": "the base of flexarm's cache locator",
    "numba.core.caching._SourceFileBackedLocatorMixin": "its source-file stamp",
    "numba.core.caching.CacheImpl._locator_classes": "registering the locator",
    "Dispatcher._cache._cache_file._index_path": "whether a kernel is cached",
    "numba.np.unsafe.ndarray.to_fixed_tuple": "an array state as a tuple",
    "njit(_nrt=...)": "the lockstep loop without reference counting",
    "njit(no_cpython_wrapper=..., no_cfunc_wrapper=...)": "callees compiled without wrappers",
    "numba.core.registry.CPUDispatcher": "the callee dispatcher's base class",
    "numba.core.untyped_passes.InlineInlinables": "the lane loops' inlining pass",
    "numba.core.compiler.DefaultPassBuilder": "the lane loops' compiler pipeline",
    "numba.core.codegen.JITCodeLibrary": "callees' code without machine code of their own",
    "numba.core.compiler.Compiler": "the callees' compiler (their code library)",
}


class NumbaInternalsChanged(ImportError):
    """A numba internal flexarm uses is gone or changed (see :data:`INTERNALS`)."""


def _fail(name: str, why: str):
    raise NumbaInternalsChanged(
        f"numba {numba.__version__}: {name} ({INTERNALS[name]}) {why}; flexarm supports the "
        "numba releases pinned in its pyproject.toml")


def locator_bases() -> tuple[type, type]:
    """The base classes of a source-file-backed numba cache locator."""
    return caching._SourceFileBackedLocatorMixin, caching._CacheLocator


def register_locator(cls: type) -> None:
    """Make ``cls`` the first locator numba asks for a function's cache directory."""
    if cls not in caching.CacheImpl._locator_classes:
        caching.CacheImpl._locator_classes.insert(0, cls)


def index_path(dispatcher) -> str:
    """The path of the index file of ``dispatcher``'s on-disk cache (exists once cached)."""
    return dispatcher._cache._cache_file._index_path


def to_fixed_tuple():
    """numba's ``to_fixed_tuple(array, n)`` intrinsic."""
    from numba.np.unsafe.ndarray import to_fixed_tuple as f

    return f


def nrt_option(enabled: bool) -> dict:
    """The ``njit`` keyword that turns reference counting on or off."""
    return {"_nrt": bool(enabled)}


#: the njit options of a function compiled for compiled callers only
CALLEE_OPTIONS = {"no_cpython_wrapper": True, "no_cfunc_wrapper": True}


class CalleeDispatcher(CPUDispatcher):
    """A dispatcher compiled without the wrappers that calls from Python (and C) go
    through; compiled callers call its code directly, as any numba callee.

    Calling its own compiled code from Python would jump through a wrapper that does not
    exist, so a call from Python goes to :attr:`python_twin` instead: the same function
    compiled with its wrappers, on first use (a test, a check in Python). The twin is a
    copy of the function under another qualified name, so numba caches it in files of its
    own (numba's cache index does not record the wrapper options)."""

    def __call__(self, *args, **kwargs):
        return self.python_twin(*args, **kwargs)

    @property
    def python_twin(self):
        twin = self.__dict__.get("_python_twin")
        if twin is None:
            f = self.py_func
            g = types.FunctionType(f.__code__, f.__globals__, f.__name__, f.__defaults__,
                                   f.__closure__)
            g.__kwdefaults__ = f.__kwdefaults__
            g.__qualname__ = f"{f.__qualname__}__python"
            g.__module__ = f.__module__
            g.__doc__ = f.__doc__
            options = self.__dict__.get("_njit_options")
            if options is None:  # rebuilt by numba (unpickled in another process)
                options = {k: v for k, v in self.targetoptions.items()
                           if k not in CALLEE_OPTIONS and k != "nopython"}
                options["cache"] = self._cache is not None and not isinstance(
                    self._cache, caching.NullCache)
            twin = numba.njit(**options)(g)
            self.__dict__["_python_twin"] = twin
        return twin


#: the name prefix of the global variable that holds a compiled function's environment
ENV_PREFIX = "_ZN08NumbaEnv"


class CalleeLibrary(JITCodeLibrary):
    """The code library of a function compiled for compiled callers only.

    numba finalises every function's library the same way: it links in the modules of all
    its callees, optimises the whole module and makes machine code of it. A function's
    code is then compiled to machine code once for itself and once more for every caller
    up the chain, all of which link it in again; for a callee that nobody calls from
    Python, only the code linked into a caller ever runs. This library optimises its
    module as numba does (the module its callers link in, and the disk cache keeps, is
    numba's own, bit for bit) and skips the machine code: the module numba adds to its
    execution engine holds only the function's environment global, which numba sets by
    name (and caches as object code, so a cached callee loads as any other).

    (Skipping the module optimisation too saves a little more of a cold compile, but moves
    that work onto every new caller of a cached callee, such as a user's first
    controller, which would link the callees' modules unoptimised: not done.)"""

    def _finalize_final_module(self):
        module = self._final_module
        self._finalize_dynamic_globals()
        self._verify_declare_only_symbols()
        shared = module.clone()  # for linking: exported functions linkonce_odr, as numba's
        for fn in shared.functions:
            if not fn.is_declaration and fn.linkage == llvm.Linkage.external:
                fn.linkage = "linkonce_odr"
        self._shared_module = shared
        envs = "".join(f'@"{gv.name}" = common global i8* null\n'
                       for gv in module.global_variables if gv.name.startswith(ENV_PREFIX))
        stub = llvm.parse_assembly(str(self._codegen._create_empty_module(self.name)) + envs)
        stub.name = module.name
        self._final_module = stub
        super()._finalize_final_module()


def defines_functions(module) -> bool:
    """Whether an LLVM module (``llvmlite.binding``) defines any function."""
    return any(not fn.is_declaration for fn in module.functions)


class CalleeCompiler(Compiler):
    """numba's compiler, with a :class:`CalleeLibrary` for a function compiled without
    wrappers (a twin compiled with them gets numba's own library)."""

    def compile_extra(self, func):
        flags = self.state.flags
        if self.state.library is None and flags.no_cpython_wrapper and flags.no_cfunc_wrapper:
            library = self.state.targetctx.codegen().create_library(func.__qualname__)
            library.__class__ = CalleeLibrary
            library.enable_object_caching()
            self.state.library = library
        return super().compile_extra(func)


def callee(fn, options: dict):
    """``numba.njit(**options)(fn)`` compiled without wrappers: a
    :class:`CalleeDispatcher` (``fn`` itself when numba's JIT is disabled), its code in a
    :class:`CalleeLibrary` unless ``options`` name a pipeline that is not a
    :class:`CalleeCompiler`."""
    options = {"pipeline_class": CalleeCompiler, **options}
    disp = numba.njit(**options, **CALLEE_OPTIONS)(fn)
    if not isinstance(disp, CPUDispatcher):  # NUMBA_DISABLE_JIT: the Python function
        return disp
    disp.__class__ = CalleeDispatcher
    disp.__dict__["_njit_options"] = dict(options)
    return disp


#: the Python functions whose IR the lane loops take in (``flexarm._jit.njit(inline=
#: INLINE_IN_LANES)``; callees of callees too, as their bodies join the loop's IR)
LANE_INLINED: set = set()


def _called_function(func_ir, expr):
    """The Python function behind the dispatcher that call ``expr`` calls, as numba's
    inlining pass finds it (a global, or an attribute of an imported module), or None."""
    try:
        target = func_ir.get_definition(expr.func)
        if getattr(target, "op", None) == "getattr":
            value = resolve_func_from_module(func_ir, target)
        else:
            value = getattr(target, "value", None)
    except Exception:  # not resolvable here: numba's own pass decides
        return None
    return getattr(value, "py_func", None)


@register_pass(mutates_CFG=True, analysis_only=False)
class InlineIntoLanes(InlineInlinables):
    """numba's inlining pass, which also inlines every function of :data:`LANE_INLINED`
    (the pass of :class:`LaneLoopCompiler`, the lane loops' pipeline)."""

    _name = "flexarm_inline_into_lanes"

    def _do_work(self, state, work_list, block, i, expr, inline_worker):
        fn = _called_function(state.func_ir, expr)
        if fn is not None and fn in LANE_INLINED:
            _, _, _, new_blocks = inline_worker.inline_function(state.func_ir, block, i, fn)
            for blk in new_blocks:
                work_list.append(blk)
            return True
        return super()._do_work(state, work_list, block, i, expr, inline_worker)


class LaneLoopCompiler(CalleeCompiler):
    """numba's compiler with :class:`InlineIntoLanes` in place of its inlining pass:
    ``njit(pipeline_class=LaneLoopCompiler)`` compiles a lane loop."""

    def define_pipelines(self):
        if self.state.flags.force_pyobject:  # pragma: no cover - flexarm is nopython only
            return super().define_pipelines()
        pm = DefaultPassBuilder.define_nopython_pipeline(self.state)
        if not any(p is InlineInlinables for p, _ in pm.passes):
            _fail("numba.core.untyped_passes.InlineInlinables",
                  "is not in numba's nopython pipeline")
        pm.passes = [(InlineIntoLanes if p is InlineInlinables else p, what)
                     for p, what in pm.passes]
        pm.finalize()
        return [pm]


def check() -> None:
    """Raise :class:`NumbaInternalsChanged` naming the first internal that is not as used."""
    for attr in ("_CacheLocator", "_SourceFileBackedLocatorMixin", "CacheImpl"):
        if not hasattr(caching, attr):
            _fail(f"numba.core.caching.{attr}" if attr != "CacheImpl"
                  else "numba.core.caching.CacheImpl._locator_classes", "is gone")
    if not isinstance(getattr(caching.CacheImpl, "_locator_classes", None), list):
        _fail("numba.core.caching.CacheImpl._locator_classes", "is not a list")
    for method in ("get_cache_path", "from_function", "get_source_stamp",
                   "get_suitable_cache_subpath"):
        if not any(hasattr(b, method) for b in locator_bases()):
            _fail("numba.core.caching._CacheLocator", f"has no {method}")
    try:
        to_fixed_tuple()
    except ImportError:
        _fail("numba.np.unsafe.ndarray.to_fixed_tuple", "cannot be imported")
    from numba.core.options import TargetOptions  # noqa: F401  (public enough: njit's own)
    from numba.core.cpu import CPUTargetOptions

    if "_nrt" not in dir(CPUTargetOptions):
        _fail("njit(_nrt=...)", "is not an option of the CPU target")

    @numba.njit(cache=True)
    def probe(x):  # in flexarm's file: cached under flexarm's directory
        return x + 1.0

    probe(1.0)
    try:
        path = index_path(probe)
    except AttributeError as exc:
        _fail("Dispatcher._cache._cache_file._index_path", f"is gone ({exc})")
    if not isinstance(path, str) or not path.endswith(".nbi"):
        _fail("Dispatcher._cache._cache_file._index_path", f"is {path!r}, not an .nbi file")
    for option in CALLEE_OPTIONS:
        if option not in dir(CPUTargetOptions):
            _fail("njit(no_cpython_wrapper=..., no_cfunc_wrapper=...)",
                  f"{option} is not an option of the CPU target")

    def twice(x):
        return 2.0 * x

    inner = callee(twice, {})
    if not isinstance(inner, CPUDispatcher):
        _fail("numba.core.registry.CPUDispatcher", "is not the class njit returns")

    @numba.njit
    def outer(x):
        return inner(x) + 1.0

    if outer(1.5) != 4.0 or inner(1.5) != 3.0:  # compiled, then Python, callers
        _fail("njit(no_cpython_wrapper=..., no_cfunc_wrapper=...)",
              "gives another result through a compiled caller or the Python twin")
    if inner.python_twin is inner or not inner.signatures:
        _fail("numba.core.registry.CPUDispatcher",
              "did not compile the callee for its compiled caller")
    for method in ("_finalize_final_module", "_finalize_dynamic_globals",
                   "_verify_declare_only_symbols", "_get_module_for_linking"):
        if not callable(getattr(JITCodeLibrary, method, None)):
            _fail("numba.core.codegen.JITCodeLibrary", f"has no {method}")
    library = inner.overloads[inner.signatures[0]].library
    if not isinstance(library, CalleeLibrary) or defines_functions(library._final_module):
        _fail("numba.core.compiler.Compiler", "gave the callee numba's own code library")
    if not defines_functions(library._get_module_for_linking()):
        _fail("numba.core.codegen.JITCodeLibrary", "has no module for its callers to link")
    if isinstance(inner.python_twin.overloads[inner.python_twin.signatures[0]].library,
                  CalleeLibrary):
        _fail("numba.core.compiler.Compiler", "gave the Python twin a callee's code library")

    def plus_one(x):
        return x + 1.0

    leaf = callee(plus_one, {})
    LANE_INLINED.add(plus_one)
    try:
        @numba.njit(pipeline_class=LaneLoopCompiler)
        def lane_loop(x):
            return leaf(x)

        @numba.njit
        def other(x):
            return leaf(x)

        if lane_loop(1.0) != 2.0 or other(1.0) != 2.0:
            _fail("numba.core.untyped_passes.InlineInlinables", "changed a result")
        if len(leaf.signatures) != 1:  # compiled for other, inlined into lane_loop
            _fail("numba.core.untyped_passes.InlineInlinables",
                  f"inlined {2 - len(leaf.signatures)} of two calls, not one")
    finally:
        LANE_INLINED.discard(plus_one)
