"""Typed errors of the physics layer (rooted at :class:`gsr_sym.errors.GsrError`)."""

from __future__ import annotations

import importlib.util

from gsr_sym.errors import GsrError

INSTALL_HINT = "pip install 'gsr-sym[sim]'"


class SimError(GsrError):
    """A scene cannot be built or an action cannot be set up in the physics."""


class SimUnavailable(SimError):
    """pybullet or OMPL is not installed."""


def require_sim() -> None:
    """Raise :class:`SimUnavailable` (with the install command) unless pybullet and OMPL import."""
    missing = [m for m in ("pybullet", "ompl", "numpy") if importlib.util.find_spec(m) is None]
    if missing:
        raise SimUnavailable(f"the physics layer needs {', '.join(missing)}: {INSTALL_HINT}")


class SkillError(SimError):
    """A skill cannot be grounded in the current poses; ``cause`` names why (``no_room``, ...)."""

    def __init__(self, cause: str, message: str, **kw) -> None:
        super().__init__(message, **kw)
        self.cause = cause
