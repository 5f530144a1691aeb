"""How the inner kernels are compiled: :data:`no_alloc`, numba without reference counting, and
:data:`inner`, without the wrapper that a call from Python needs.

The kernels of the inner loop (the spatial transforms, the articulated-body algorithm, the
plant's derivative, RK4, the amplifier) allocate nothing, so they are compiled without numba's
reference counting (``_nrt=False``): with it, every array argument and every view costs an atomic
increment and decrement, which took about half of the ABA's time (measured with perf on the
SCARA: 2.2 us per ABA with it, 1.1 us without). They take whole arrays and row indices, not
views. ``_nrt`` is an option of numba's CPU target since 2015, not of its public signature;
if a numba release drops it, the kernels are compiled with reference counting, just slower.

A kernel only other kernels call (:data:`inner`, :data:`no_alloc_inner`) is compiled without
numba's CPython and C wrappers (``no_cpython_wrapper``, ``no_cfunc_wrapper``: numba's options
for the implementations of its own ``overload``): the wrapper converts Python arguments, and
for a kernel taking named tuples of arrays it is a large function of its own to optimise and
generate (a fifth of the IR of a first run; 2 s of it). Such a kernel refuses a call from Python
(:class:`CompiledOnly`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from numba import config, njit
from numba.core.cpu import CPUTargetOptions
from numba.core.registry import CPUDispatcher

_NO_REFCOUNT = {"_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {}


class CompiledOnly(CPUDispatcher):
    """The dispatcher of a kernel compiled for compiled callers only (no wrapper for Python)."""

    def __call__(self, *args: Any, **kws: Any) -> Any:
        raise TypeError(
            f"{self.py_func.__module__}.{self.py_func.__qualname__} is called from compiled "
            "code only (it is compiled without a wrapper for Python)"
        )


def compiled_only(**options: Any) -> Callable[[Callable[..., Any]], Any]:
    """A decorator like ``njit(cache=True, **options)`` for a kernel only kernels call: compiled
    without the CPython and C wrappers, refusing a call from Python."""
    targetoptions = {"nopython": True, "boundscheck": None, **options,
                     "no_cpython_wrapper": True, "no_cfunc_wrapper": True}  # fmt: skip

    def decorate(py_func: Callable[..., Any]) -> Any:
        if getattr(config, "DISABLE_JIT", False):  # numba.config sets its names at run time
            return py_func
        kernel = CompiledOnly(py_func=py_func, locals={}, targetoptions=dict(targetoptions))
        kernel.enable_caching()
        return kernel

    return decorate


#: The decorator of a kernel that allocates nothing (cached, numpy's error model).
no_alloc = njit(cache=True, error_model="numpy", **_NO_REFCOUNT)  # type: ignore[call-overload]
#: :data:`no_alloc`, inlined into its caller at numba's level: for the passes of one algorithm
#: written as functions of their own (the ABA's three), which then compile as one function, and
#: for the layers between a kernel and its callers (the plant's derivative and RK4 in the
#: sampling period): each kernel compiled apart is a library whose optimisation and machine
#: code repeat those of everything it calls (compiling the derivative alone: 5.8 -> 4.9 s).
no_alloc_inline = njit(  # type: ignore[call-overload]
    cache=True, error_model="numpy", inline="always", **_NO_REFCOUNT
)
#: A kernel only other kernels call (cached, numpy's error model, no wrapper for Python).
inner = compiled_only(error_model="numpy")
#: :data:`no_alloc` for a kernel only other kernels call.
no_alloc_inner = compiled_only(error_model="numpy", **_NO_REFCOUNT)
