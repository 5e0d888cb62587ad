"""The decorators of the compiled kernels (:mod:`ofrf.solve._kernels`, :mod:`ofrf.vehicle._ride_kernel`):
numba's ``njit`` (with or without a Python entry), or the identity in the solvers' interpreted copy.

:mod:`ofrf.solve._kernels` is loaded twice at most: as itself (compiled by numba) and, by
:mod:`ofrf.solve._backend`, as :data:`INTERPRETED_MODULE`, the same source run by Python.
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Callable, Iterator
from typing import Any

__all__ = ["INTERPRETED_MODULE", "compile_vectorized", "jit_decorator", "vectorizing"]

#: the module name of the solver kernels' interpreted copy (inside :mod:`ofrf.solve`, for its relative imports)
INTERPRETED_MODULE = "ofrf.solve._kernels_interpreted"


def jit_decorator(module_name: str, *, helper: bool = False, allocates: bool = False) -> Callable[..., Any]:
    """numba's ``njit`` for a kernel module, the identity decorator for the kernels' interpreted copy.

    Parameters
    ----------
    module_name
        ``__name__`` of the module that decorates its kernels.
    helper
        For the functions that only other kernels call: compiled without numba's Python entry (the wrapper
        that unboxes a Python call's arguments, a large share of a small function's compile time: some 10 %
        of the whole kernel groups'). Calling one from Python raises :class:`TypeError` (numba itself would
        crash the interpreter: there is nothing to call). Nor is a helper's own machine code generated, nor
        cached: numba links its LLVM IR into every caller and emits it there, so no code of its own is ever
        run (see :func:`_codeless_compiler`). Decorated with ``optimised_by_callers=True``, its module is not
        optimised on its own either: its callers optimise it, linked into theirs.
    allocates
        For a ``helper`` that creates arrays. Every other helper is compiled without numba's reference counting
        (``_nrt=False``): numba counts the references to each array a function receives, views and tuples of
        arrays included, by atomic increments and decrements at its entry, its exits and around its calls,
        and on 2 cores these took about 70 % of a harmonic-balance residual of 15 unknowns (0.91 µs against
        0.32 µs without). A helper without it cannot allocate (numba refuses to compile one that does) and
        must not return an array it did not receive.

    Returns
    -------
    callable
        ``numba.njit`` (``helper``: a variant of it); in :data:`INTERPRETED_MODULE` a decorator that returns
        the function itself, used as ``@njit`` or ``@njit(cache=True, ...)`` alike.

    Examples
    --------
    >>> identity = jit_decorator(INTERPRETED_MODULE)
    >>> f = identity(cache=True)(lambda x: x + 1)
    >>> f(1), identity(f) is f
    (2, True)
    >>> inner = jit_decorator(__name__, helper=True)(lambda x: x + 1)
    >>> inner(1)
    Traceback (most recent call last):
    ...
    TypeError: <lambda> runs inside compiled kernels only: it has no Python entry
    """
    if module_name != INTERPRETED_MODULE:
        from numba import njit

        _pause_collector_while_compiling()
        return _without_python_entry(njit, counted=allocates) if helper else njit

    def identity(*args: Any, **options: Any) -> Any:
        return _applied(lambda f: f, args, options)

    return identity


def _applied(build: Callable[[Callable[..., Any]], Any], args: tuple[Any, ...], options: dict[str, Any]) -> Any:
    """``build(f)`` for a bare ``@decorator``, ``build`` itself for ``@decorator(option=...)``."""
    if len(args) == 1 and callable(args[0]) and not options:
        return build(args[0])
    return build


def _without_python_entry(njit: Callable[..., Any], *, counted: bool) -> Callable[..., Any]:
    """``njit`` whose dispatchers have no Python (nor C-callback) wrapper and refuse calls from Python, and
    without reference counting unless ``counted``."""

    from numba.extending import is_jitted

    def decorate(*args: Any, **options: Any) -> Any:
        def build(func: Callable[..., Any]) -> Any:
            extra: dict[str, Any] = {} if counted else {"_nrt": False}
            compiler = _codeless_compiler(bool(options.pop("optimised_by_callers", False)))
            if compiler is not None:  # (then it has no code of its own to cache)
                extra["pipeline_class"] = compiler
                options.pop("cache", None)
            dispatcher = njit(no_cpython_wrapper=True, no_cfunc_wrapper=True, **extra, **options)(func)
            if is_jitted(dispatcher):  # (with NUMBA_DISABLE_JIT=1 numba gives the function back: left as it is)
                dispatcher.__class__ = _refusing(type(dispatcher))
            return dispatcher

        return _applied(build, args, options)

    return decorate


@functools.cache
def _pause_collector_while_compiling() -> None:
    """Pause Python's cyclic garbage collector while numba compiles a kernel of ofrf (once per process).

    numba builds its IR, types and LLVM modules as millions of Python objects that live until the end of a
    kernel's compilation, and the collector's passes walk them all again and again: compiling every kernel
    group in one process from an empty cache, collections took 7.8–9.2 s of 64–83 s (11–12 %), 6.6–7.6 s
    of it in 28 full passes. The collector is disabled when numba starts compiling one of ofrf's kernels
    (loading one from the cache is not compiling) and enabled again when that compilation ends, successful
    or not, if it was enabled before; its next pass then collects the compilation's garbage once. The same
    compilation now spends 2.7–3.0 s in collections, and its peak resident memory is 453 MB against 417 MB.
    Other functions' compilations, the user's own included, are left as they are.
    """
    import gc

    from numba.core import event

    class PauseCollector(event.Listener):  # type: ignore[misc]
        depth = 0  # (nested compilations: a kernel compiles its callees while it is typed)
        resume = False

        def on_start(self, ev: event.Event) -> None:
            if self.depth == 0:
                if not _is_ofrf_kernel(ev):
                    return
                self.resume = gc.isenabled()
                gc.disable()
            self.depth += 1

        def on_end(self, ev: event.Event) -> None:
            if self.depth == 0:
                return
            self.depth -= 1
            if self.depth == 0 and self.resume:
                gc.enable()

    event.register("numba:compile", PauseCollector())


def _is_ofrf_kernel(ev: Any) -> bool:
    """Whether a ``numba:compile`` event compiles a function of ofrf."""
    function = getattr((ev.data or {}).get("dispatcher"), "py_func", None)
    return (getattr(function, "__module__", None) or "").startswith("ofrf.")


@functools.cache
def _codeless_compiler(optimised_by_callers: bool = False) -> type | None:
    """numba's compiler for the helpers: the usual pipeline, whose code library generates no machine code.

    numba compiles every function into a code library of its own: it optimises the function's LLVM module,
    then generates its machine code. A caller links the callee's optimised module into its own, optimises
    the whole again and generates its machine code, the callee's included. A helper's own machine code is
    thus never run (it has no Python entry), and generating it took some 5 % of the kernel groups' compile
    time (the libraries of numba's own functions, 0.3 % more, still generate theirs). The library here hands
    LLVM's execution engine only the module's environment pointers, which numba sets after compiling a
    function.

    With ``optimised_by_callers``, the library does not run LLVM's module optimisation on its module
    either: the function's own passes have simplified it, and each caller's module optimisation, which
    works through the linked helpers before their callers, optimises it where it is used. Otherwise a
    helper is optimised once alone and once more in every library that links it (a helper of a helper: in
    each library up the chain). That is for the large helpers of harmonic balance that call other helpers
    (the residual, the tail harmonics, the nonlinear forces at the samples, the lane corrector): the
    harmonic-balance group compiles in some 12 % less time. For the others, optimisation alone pays: the
    time domain's RK4 steps ran 1.6-2.0 times as long without it (their loops over the lanes, optimised
    alone, stay calls in the chunk kernel; unoptimised, they were inlined into it and ran slower), and its
    chunk kernel took longer to compile.

    Returns ``None`` where numba has no such compiler class; where its code library lacks the step this
    replaces, the helpers' libraries are left as they are (and generate their machine code).
    """
    try:
        from numba.core.compiler import Compiler
    except ImportError:
        return None

    class HelperCompiler(Compiler):  # type: ignore[misc, valid-type]
        def compile_extra(self, func: Callable[..., Any]) -> Any:
            library = self.state.targetctx.codegen().create_library(func.__qualname__)
            library.enable_object_caching()
            if hasattr(library, "_finalize_final_module") and hasattr(library, "_final_module"):
                library.__class__ = _library_without_code(type(library), optimised_by_callers)
            self.state.library = library
            return super().compile_extra(func)

    return HelperCompiler


@functools.cache
def _library_without_code(base: type, optimised_by_callers: bool = False) -> type:
    """A subclass of numba's code library that hands the execution engine the environment pointers of its
    module only, and with ``optimised_by_callers`` leaves its module's optimisation to the callers (see
    :func:`_codeless_compiler`)."""

    class HelperLibrary(base):  # type: ignore[misc, valid-type]
        def _optimize_final_module(self) -> None:
            if not optimised_by_callers:
                super()._optimize_final_module()

        def _finalize_final_module(self) -> None:
            module = self._final_module
            self._final_module = _environments_of(module)
            try:
                super()._finalize_final_module()
            finally:
                self._final_module = module  # (what callers link)

    return HelperLibrary


def _environments_of(module: Any) -> Any:
    """An LLVM module of the environment pointers that ``module`` defines (numba's ``NumbaEnv`` globals)."""
    from llvmlite import binding

    lines = [f'target triple = "{module.triple}"', f'target datalayout = "{module.data_layout}"']
    lines += [str(variable) for variable in module.global_variables
              if "NumbaEnv" in variable.name and not variable.is_declaration]
    environments = binding.parse_assembly("\n".join(lines))
    environments.name = module.name
    return environments


@functools.cache
def _refusing(base: type) -> type:
    """A subclass of numba's dispatcher class whose Python call raises (compiled callers do not go through
    it)."""

    class KernelHelper(base):  # type: ignore[misc, valid-type]
        def __call__(self, *args: Any, **kwargs: Any) -> Any:
            raise TypeError(f"{self.py_func.__name__} runs inside compiled kernels only: it has no Python entry")

    return KernelHelper


def compile_vectorized(kernel: Any, *args: Any) -> None:
    """Compile a range kernel, ``kernel(lo, hi, *args)``, with LLVM's superword-level-parallelism vectorizer
    on (:func:`vectorizing`), by a call on the empty range ``(0, 0)`` that runs nothing.

    For the kernels written on tuples of numbers that the pass turns into vector instructions (the ride
    kernel's lanes, the LU's row chunks). Nothing is done once ``kernel`` has compiled or loaded its code
    in this process, nor for a plain Python function (the interpreted copy).

    Parameters
    ----------
    kernel
        A numba dispatcher whose first two arguments are a range ``lo, hi`` (or a plain function).
    *args
        Its other arguments, as the real calls pass them (their types select what is compiled).
    """
    if getattr(kernel, "overloads", None) is None or kernel.overloads:
        return
    with vectorizing():  # (the kernel compiles here, or loads from the cache)
        kernel(0, 0, *args)


@contextlib.contextmanager
def vectorizing() -> Iterator[None]:
    """LLVM's superword-level-parallelism vectorizer on inside the block, for the compilation of the kernels
    that need it (numba reads the setting when it optimises a function and leaves the pass off by default;
    it is restored after, so nothing else compiled in the process is affected)."""
    import numba

    old = getattr(numba.config, "SLP_VECTORIZE", None)
    if old is None:  # (a numba without the setting: the kernels compile without it, slower)
        yield
        return
    numba.config.SLP_VECTORIZE = 1
    try:
        yield
    finally:
        numba.config.SLP_VECTORIZE = old
