"""The plant's backend: the compiled kernels when they cover every joint, else Pinocchio's.

:func:`choose_backend` is the one rule; :func:`voltarm.plants.electric_arm` builds the plant
that it names.
"""

from __future__ import annotations

import pinocchio as pin

from voltarm.errors import BackendError
from voltarm.kernels.tree import KinematicTree

#: The values of ``backend`` (and of the configuration's ``integration.backend``).
BACKENDS = ("auto", "compiled", "pinocchio")


def choose_backend(model: pin.Model, backend: str = "auto") -> tuple[str, str]:
    """The plant backend for a rigid-body model, and why.

    Args:
        model: The plant's Pinocchio model.
        backend: ``"auto"`` (the compiled kernels when they cover every joint, else Pinocchio),
            ``"compiled"`` or ``"pinocchio"``.

    Returns:
        ``(backend, reason)``: ``"compiled"`` or ``"pinocchio"``, and a one-line reason when
        ``auto`` took Pinocchio (empty otherwise).

    Raises:
        BackendError: On an unknown backend, or with ``"compiled"`` when the kernels do not
            cover a joint (``.joint`` names it).
    """
    if backend not in BACKENDS:
        raise BackendError(f"unknown plant backend {backend!r}; valid: {', '.join(BACKENDS)}")
    if backend == "pinocchio":
        return "pinocchio", ""
    try:
        KinematicTree.from_pinocchio(model)
    except BackendError as exc:
        if backend == "compiled":
            raise BackendError(
                f"the compiled plant cannot simulate this arm: {exc}; use the Pinocchio "
                "backend (or auto, which falls back to it)",
                joint=exc.joint,
            ) from exc
        return "pinocchio", f"Pinocchio backend instead of the compiled one: {exc}"
    return "compiled", ""
