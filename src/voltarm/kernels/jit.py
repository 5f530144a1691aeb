"""How the inner kernels are compiled: :data:`no_alloc`, numba without reference counting.

The kernels of the inner loop (the spatial transforms, the articulated-body algorithm, the
plant's derivative, RK4, the amplifier) allocate nothing, so they are compiled without numba's
reference counting (``_nrt=False``): with it, every array argument and every view costs an atomic
increment and decrement, which took about half of the ABA's time (measured with perf on the
SCARA: 2.2 us per ABA with it, 1.1 us without). They take whole arrays and row indices, not
views. ``_nrt`` is an option of numba's CPU target since 2015, not of its public signature;
if a numba release drops it, the kernels are compiled with reference counting, just slower.
"""

from __future__ import annotations

from numba import njit
from numba.core.cpu import CPUTargetOptions

_NO_REFCOUNT = {"_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {}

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
