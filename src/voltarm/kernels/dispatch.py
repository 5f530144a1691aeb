"""The one dispatch from a compiled controller to its tick (numba), fed by the controllers.

A controller's compiled tick is ``tick(k, x, X_d, V_d, A_d, tree, params, state, log)``: it reads
the measured ``x = [q, qd, ...]`` and row k of the desired path, updates its state in place and
writes row k of its record (``v_cmd``, ``sigma_min`` and its telemetry). Each controller module
registers its tick under the type of its kernel parameters (a ``NamedTuple`` of its own) with
:func:`register_tick` when it is imported; compiled code calls :func:`controller_tick`, which
numba resolves at compile time to the tick registered for the type of ``params``. The compiled
closed loop (:mod:`voltarm.kernels.loop`) calls it at every row, and a controller's Python
``step`` at row 0 of a one-row record through :func:`tick_once`. The kernels never import the
controllers: the registry is filled from the other side.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit, types
from numba.extending import intrinsic

from voltarm.kernels.tree import Tree

__all__ = ["TICKS", "controller_tick", "register_tick", "tick_once"]

#: The compiled tick of each kernel-parameters type.
TICKS: dict[type, Any] = {}


def register_tick(params_type: type, tick: Any) -> None:
    """Make :func:`controller_tick` call ``tick`` (a numba function) for ``params_type``.

    Raises:
        ValueError: If ``params_type`` has a tick already (each controller's kernel parameters
            are a type of its own).
    """
    if params_type in TICKS:
        raise ValueError(f"{params_type.__qualname__} has a compiled tick already")
    TICKS[params_type] = tick


def _controller_tick(typingctx, k, x, X_d, V_d, A_d, tree, params, state, log):  # type: ignore[no-untyped-def]
    """The tick registered for the type of ``params``, called from compiled code as
    ``controller_tick(k, x, X_d, V_d, A_d, tree, params, state, log)``.

    A direct call of the tick's dispatcher, resolved at compile time: the tick is compiled (or
    loaded from the cache) as a kernel of its own and linked into the caller, like any kernel
    a kernel calls. (A jitted function in between, as ``numba.extending.overload`` makes,
    would be one library more whose optimisation and machine code repeat the whole tick's:
    1.3 s of a first run.)
    """
    cls = getattr(params, "instance_class", None)
    tick = TICKS.get(cls) if isinstance(cls, type) else None
    if tick is None:
        return None
    callee = types.Dispatcher(tick)
    args = tuple(types.unliteral(a) for a in (k, x, X_d, V_d, A_d, tree, params, state, log))
    sig = typingctx.resolve_function_type(callee, args, {})
    if sig is None:
        return None

    def codegen(context: Any, builder: Any, signature: Any, llargs: Any) -> Any:
        return context.get_function(callee, sig)(builder, llargs)

    return sig, codegen


#: :func:`_controller_tick` for compiled code: ``controller_tick(k, x, X_d, V_d, A_d, tree,
#: params, state, log)`` calls the tick registered for the type of ``params``.
controller_tick: Any = intrinsic(_controller_tick)


@njit(cache=True, error_model="numpy")
def tick_once(
    x: np.ndarray, path: np.ndarray, tree: Tree, params: tuple, state: tuple, log: tuple
) -> None:  # pragma: no cover - compiled
    """One tick at row 0 for a call from Python; ``path`` stacks ``X_d, V_d, A_d`` as
    (3, 1, 3)."""
    controller_tick(0, x, path[0], path[1], path[2], tree, params, state, log)
