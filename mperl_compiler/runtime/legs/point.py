"""Point legs: slides from fixed base points to one point, the end effector (a cable
cam, a tripod of slides meeting in a ball joint), solved in closed form."""

from __future__ import annotations

import numpy as np

from ..closed_form import ClosedFormLegs, PoseFit, solver
from .common import (
    _aim,
    _beyond_reach,
    _choose,
    _reach_from_base,
    _sides,
    _trilaterate,
    _trilaterate_many,
)


@solver("points")
class PointLegs(ClosedFormLegs):
    """Slides from fixed base points to one point, the end effector (``point_legs`` in
    ``model/closed_form.py``: a cable cam, a tripod of slides meeting in a ball joint).

    Inverse kinematics: each length is the point's distance from its base point, the base
    angles (Z-Y, a Z-Y-X base keeping its spin) point the slide at it, and whatever turns at
    the point is left as it is.  Forward kinematics: Newton on the point (``_trilaterate``).
    """

    exact = True  # the lengths are the distances: nothing else reaches the point
    values_suffice = False  # (``solve`` also points the base angles: theirs may refuse)
    # Point targets only: a 4x4 target's orientation is for the idle turns at the point,
    # which the numeric solver sets (these legs leave them as they are).
    posed = False

    def __init__(self, data: dict, kin):
        self.kin = kin
        legs = data["legs"]
        self.M0 = np.array([leg["M0"] for leg in legs], dtype=float)
        self.o0 = self.M0[:, :3, 3]
        self.actuators = np.array([leg["length"] for leg in legs], dtype=int)
        self.base2 = np.array([leg["base"][:2] for leg in legs], dtype=int)

    def beyond(self, p: np.ndarray) -> float:
        """``_beyond_reach``: the legs meet in the end effector's origin."""
        return _beyond_reach(self, p, 0.0)

    def sides(self, T: np.ndarray, lengths: np.ndarray) -> np.ndarray | None:
        """``_sides`` of three legs' point (poses ``T`` (B, 4, 4), with their ``lengths``):
        which side of the plane through the base points it is on; None for other counts."""
        if len(self.o0) != 3:
            return None
        v = T[:, None, :3, 3] - self.o0
        return _sides(v, np.prod(np.sqrt((v * v).sum(2)), axis=1))

    def side(self, T: np.ndarray, lengths: np.ndarray) -> float | None:
        """``sides`` of one configuration."""
        sides = self.sides(T[None], None)
        return None if sides is None else float(sides[0])

    def solve(self, T: np.ndarray, x0: np.ndarray) -> np.ndarray | None:
        """All leg variables putting the point at ``T``'s position, angles nearest ``x0``'s;
        None where a leg cannot (a length or an angle outside its limits)."""
        X, ok = self.solve_many(T[None], x0)
        return X[0] if ok[0] else None

    def solve_many(self, T: np.ndarray, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``solve`` for poses ``T`` (B, 4, 4): configurations (B, n) and the reached mask."""
        batch = len(T)
        v, d, ok = _reach_from_base(self, T[:, None, :3, 3])
        X = np.repeat(x0[None], batch, axis=0)
        X[:, self.actuators] = d
        base, fits = _choose(_aim(v.reshape(-1, 3)), x0, self.base2, self.kin, batch)
        X[:, self.base2] = base
        return X, ok & fits

    def forward(
        self, T0: np.ndarray, lengths: np.ndarray, tol: float, max_iter: int = 50
    ) -> PoseFit:
        """The point with these lengths, by Newton from ``T0``'s (its orientation kept)."""
        p, err = _trilaterate(T0[:3, 3], self.o0, lengths, tol, max_iter)
        T = T0.copy()
        T[:3, 3] = p
        return PoseFit(T, err, err < tol)

    def forward_many(
        self, T0: np.ndarray, lengths: np.ndarray, tol: np.ndarray, max_iter=50
    ) -> PoseFit:
        """``forward`` for many starts and lengths (B, L) at once, step for step."""
        base = np.broadcast_to(self.o0, (len(T0),) + self.o0.shape)
        p, err = _trilaterate_many(T0[:, :3, 3], base, lengths, tol, max_iter)
        T = T0.copy()
        T[:, :3, 3] = p
        return PoseFit(T, err, err < tol)
