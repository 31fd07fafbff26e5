"""Motor loads: the static torque or force each motor must deliver to hold the robot.

Self-contained (numpy only) so the controller backend can inline it.  The data (``MODEL
["loads"]``, written by ``mperl_compiler/statics.py``) are the frames the printed and bought
parts move with, each part's mass and centre of mass in its frame, the gravity vector and
each motor's drive with its rated value.

The mechanism's potential energy is ``V(x) = -Σ m_i g·p_i(x)`` over the parts and the
payload at the end effector.  Its motions are the null space ``N`` of the closure
constraints' Jacobian (every solvable variable: passive joints move freely and carry no
torque); by virtual work the motors hold the robot where their loads ``τ`` do the work gravity
does on every motion, ``N_aᵀ·τ = Nᵀ·∇V``: for a serial arm ``τ = ∇V`` at the motors, for a
parallel robot the actuator Jacobian's transpose ``τ = J_aᵀ·w``.  With more motors than
motions (eight cables, six freedoms) the least ``τ`` that holds it is taken (least squares);
whether cables can do that without pushing is the cable statics' question (``cables.py``).
"""

from __future__ import annotations

import numpy as np

from .frames import KinematicFrame
from .se3 import ROT
from .singularity import null_space


class MotorLoads:
    """The gravity loads of one robot's motors (see the module doc).

    The frames the parts move with form a tree (each relative to its ``"parent"``, as
    ``component_frames``; without one, from the world): one pass from the base places
    them, one pass back sums each subtree's mass ``M`` and first moment ``S = Σ m p``, and
    a turn of axis ``w`` about ``o`` moving a subtree takes ``∂V/∂q = -g·(w × (S - M o))``
    (a slide along ``w``: ``-M g·w``), so the loads cost one product per frame and motion,
    linear in the robot's size."""

    def __init__(self, kin, loads: dict):
        self.kin = kin
        self.frames = [KinematicFrame(f, kin.n) for f in loads["frames"]]
        self.parent = [int(f.get("parent", -1)) for f in loads["frames"]]
        self.masses = np.asarray(loads["masses"], dtype=float).reshape(-1, 5)
        self.gravity = np.asarray(loads.get("gravity", (0.0, 0.0, -9.81)), dtype=float)
        self.payload = float(loads.get("payload", 0.0))
        self.drives = loads["drives"]  # per actuator: kind, motor, rated, unit
        # The model is in metres of kinematics; the print is ``scale`` of it.  A torque is
        # force times a printed lever arm (scale × the model's); a slide's force is the same
        # per printed or model metre of travel (both the height and the travel scale).
        scale = float(loads.get("scale", 1.0))
        self.factor = np.array([scale if d["unit"] == "N·m" else 1.0 for d in self.drives])
        # Each frame's own parts: their mass and first moment in the frame.
        self.own_mass = np.zeros(len(self.frames))
        self.own_moment = np.zeros((len(self.frames), 3))
        for k, px, py, pz, mass in self.masses:
            self.own_mass[int(k)] += mass
            self.own_moment[int(k)] += mass * np.array([px, py, pz])
        # A passive ball's three angles count as its angular velocity about the world axes
        # (``Kinematics.angular_rates``): the j-th angle's turn is about world axis j.
        self.ball_axis = {int(v): j for ball in kin.balls for j, v in enumerate(ball)}

    def gradients(self, X: np.ndarray, payload: float) -> np.ndarray:
        """``∇V`` over every variable at each configuration of ``X`` (B, n): (B, n); the
        ball joints' columns in angular velocity, as ``Kinematics.angular_rates``."""
        world, records = [], []
        for f, frame in enumerate(self.frames):
            p = self.parent[f]
            world.append(_walk(frame, None if p < 0 else world[p], X, f, records))
        mass, moment = self._subtrees(world, X.shape[0])
        grad = np.zeros((X.shape[0], self.kin.n))
        eye = np.eye(3)
        for f, kind, var, coeff, w, o in records:
            if kind == ROT:
                if var in self.ball_axis:
                    w, coeff = np.broadcast_to(eye[self.ball_axis[var]], w.shape), 1.0
                push = np.cross(w, moment[f] - mass[f][:, None] * o)
            else:
                push = mass[f][:, None] * w
            grad[:, var] -= coeff * (push @ self.gravity)
        if payload:
            kin = self.kin
            jac = kin.angular_rates({-1: kin.frames[kin.ee].evaluate(X)[1]})[-1]
            grad -= payload * (self.gravity @ jac[:, :3])
        return grad

    def _subtrees(self, world: list, B: int) -> tuple[np.ndarray, np.ndarray]:
        """Each frame's subtree mass (frames, B) and first moment in the world (frames, B,
        3), from the frames' world poses."""
        count = len(self.frames)
        mass = np.repeat(self.own_mass[:, None], B, axis=1)
        moment = np.stack(
            [
                world[f][:, :3, :3] @ self.own_moment[f] + self.own_mass[f] * world[f][:, :3, 3]
                for f in range(count)
            ]
        ).reshape(count, B, 3)
        for f in range(count - 1, -1, -1):  # children after parents: sum back to the base
            p = self.parent[f]
            if p >= 0:
                mass[p] += mass[f]
                moment[p] += moment[f]
        return mass, moment

    def gradient(self, x: np.ndarray, payload: float) -> np.ndarray:
        """``∇V`` over every variable (n) at configuration ``x`` (see ``gradients``)."""
        return self.gradients(x[None, :], payload)[0]

    def loads(self, x: np.ndarray, payload: float | None = None) -> np.ndarray:
        """The torque (N·m) or force (N) each actuator of the printed robot must deliver at
        ``x``, in the order of the actuators: positive where the motor pushes its joint's
        value up (``∂V/∂q``: what holds it against gravity)."""
        kin = self.kin
        payload = self.payload if payload is None else float(payload)
        grad = self.gradient(x, payload)
        solvable = kin.solvable
        if kin.closures:
            poses, jacs = kin.evaluate(x[None, :])
            jacs = kin.angular_rates(jacs)
            G = np.concatenate([c.residual(poses, jacs)[1][0] for c in kin.closures])
            N = null_space(G[:, solvable])
        else:
            N = np.eye(solvable.size)
        where = {int(v): i for i, v in enumerate(solvable)}
        Na = N[[where[int(a)] for a in kin.actuated]]
        # N_aᵀ τ = Nᵀ ∇V, least squares (the least τ where more motors than motions).
        return self.factor * (np.linalg.pinv(Na.T, rcond=1e-10) @ (N.T @ grad[solvable]))

    def report(self, x: np.ndarray, payload: float | None = None) -> dict[str, dict]:
        """``{actuator: {"load", "rated", "unit", "share"}}``: the load, the drive's rated
        holding value and their ratio (above 1: the motor cannot hold it)."""
        tau = self.loads(x, payload)
        out = {}
        for k, i in enumerate(self.kin.actuated):
            drive = self.drives[k]
            rated = float(drive["rated"])
            out[self.kin.names[i]] = {
                "load": float(tau[k]),
                "rated": rated,
                "unit": drive["unit"],
                "share": abs(float(tau[k])) / rated if rated > 0 else float("inf"),
            }
        return out


def _walk(frame: KinematicFrame, base: np.ndarray | None, X: np.ndarray, f: int, records):
    """The world pose (B, 4, 4) of ``frame`` placed on ``base`` (its parent's world pose;
    None: the world) at configurations ``X``; each motion's world axis and origin appended
    to ``records`` as ``(f, kind, variable, coeff, axis, origin)``."""
    B = X.shape[0]
    T = np.broadcast_to(frame.consts[0], (B, 4, 4)).copy()
    if base is not None:
        T = base @ T
    for k, (kind, axis, var, coeff, offset) in enumerate(frame.ops):
        value = coeff * X[:, var] + offset
        records.append((f, kind, int(var), coeff, T[:, :3, axis].copy(), T[:, :3, 3].copy()))
        if kind == ROT:
            a, b = (axis + 1) % 3, (axis + 2) % 3
            c, s = np.cos(value)[:, None], np.sin(value)[:, None]
            ca, cb = T[:, :3, a].copy(), T[:, :3, b]
            T[:, :3, a] = c * ca + s * cb
            T[:, :3, b] = c * cb - s * ca
        else:
            T[:, :3, 3] += value[:, None] * T[:, :3, axis]
        if not frame._identity[k + 1]:
            T = T @ frame.consts[k + 1]
    return T
