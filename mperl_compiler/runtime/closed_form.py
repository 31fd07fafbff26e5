"""The one interface of the closed-form solvers, and the registry that picks them.

A robot's model names the closed form that solves it by a key (``legs``: distance legs,
``points``: point legs, ``cranks``: crank legs, ``ur_arm``: a UR-type 6R arm; ``serial``:
the numeric serial-arm solver, chosen by the chain's shape).  Each solver's module registers
its class under that key (``@solver("cranks")``), so ``Kinematics`` finds the ones present,
and a generated controller holds only the modules its robot uses.

``ClosedFormLegs`` is what the kinematics asks of a parallel robot's legs; the flags are
class attributes every subclass sets, the optional answers have defaults here (no probing
for attributes)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

SOLVERS: dict[str, type] = {}


def solver(key: str):
    """Class decorator: register a solver class under the model key that calls for it."""

    def register(cls: type) -> type:
        SOLVERS[key] = cls
        return cls

    return register


class PoseFit(NamedTuple):
    """The legs' forward kinematics: the platform pose, the largest length error, converged."""

    T: np.ndarray
    err: float
    ok: bool


class LegValues(NamedTuple):
    """The actuator values of one pose (None where the legs refuse it) and the pose's side of
    the legs' singularities (``ClosedFormLegs.side``)."""

    values: np.ndarray | None
    side: float | None


class ClosedForm(ABC):
    """A solver of one pose in closed form: every variable reaching it, nearest ``x0``."""

    @abstractmethod
    def solve(self, T: np.ndarray, x0: np.ndarray) -> np.ndarray | None:
        """Every variable reaching pose ``T``, nearest ``x0``; None where none does."""


class ClosedFormLegs(ClosedForm):
    """A parallel robot's legs solved from the platform pose (``legs/``)."""

    exact: bool  # True: no other solver finds what this one does not
    posed: bool  # True: a pose target fixes every leg variable (False: point targets only)
    free = False  # no angle can leave its limits: every pose the Newton reaches is assembled
    values_suffice = False  # the actuator values alone answer a pose (``actuator_values``)
    actuators: np.ndarray  # the variables the legs' motors drive

    @abstractmethod
    def solve_many(self, T: np.ndarray, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``solve`` for poses ``T`` (B, 4, 4): configurations (B, n) and the reached mask."""

    @abstractmethod
    def forward(self, T0: np.ndarray, values: np.ndarray, tol: float, max_iter: int = 50):
        """The platform pose (a ``PoseFit``) with these actuator values, Newton from ``T0``."""

    @abstractmethod
    def forward_many(self, T0: np.ndarray, values: np.ndarray, tol: np.ndarray, max_iter=50):
        """``forward`` for many starts and values at once."""

    @abstractmethod
    def sides(self, T: np.ndarray, values: np.ndarray) -> np.ndarray | None:
        """Per pose, the side of the legs' singularities it lies on; None: they cannot tell."""

    @abstractmethod
    def side(self, T: np.ndarray, values: np.ndarray) -> float | None:
        """``sides`` of one configuration."""

    def actuator_values(self, T: np.ndarray, x0: np.ndarray) -> LegValues:
        """Where ``values_suffice``: the actuator values of pose ``T`` and its side."""
        raise NotImplementedError(f"{type(self).__name__} solves every variable")

    def values_many(self, T: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """``actuator_values`` of many poses at once, ``(values, reached)``; None where these
        legs have no such shortcut."""
        return None

    def beyond(self, p: np.ndarray) -> float:
        """How far point ``p`` lies, at least, outside the legs' reach (0: maybe inside)."""
        return 0.0

    def alternatives(self) -> list:
        """Other choices ``solve`` can make (``flip`` sets), fewest first; none by default."""
        return []
