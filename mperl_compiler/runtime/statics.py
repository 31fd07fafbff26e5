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
from .se3 import skew
from .singularity import null_space


class MotorLoads:
    """The gravity loads of one robot's motors (see the module doc)."""

    def __init__(self, kin, loads: dict):
        self.kin = kin
        self.frames = [KinematicFrame(f, kin.n) for f in loads["frames"]]
        self.masses = np.asarray(loads["masses"], dtype=float).reshape(-1, 5)
        self.gravity = np.asarray(loads.get("gravity", (0.0, 0.0, -9.81)), dtype=float)
        self.payload = float(loads.get("payload", 0.0))
        self.drives = loads["drives"]  # per actuator: kind, motor, rated, unit
        # The model is in metres of kinematics; the print is ``scale`` of it.  A torque is
        # force times a printed lever arm (scale × the model's); a slide's force is the same
        # per printed or model metre of travel (both the height and the travel scale).
        scale = float(loads.get("scale", 1.0))
        self.factor = np.array([scale if d["unit"] == "N·m" else 1.0 for d in self.drives])

    def gradient(self, x: np.ndarray, payload: float) -> np.ndarray:
        """``∇V`` over every variable (n) at configuration ``x``; the ball joints' columns in
        angular velocity, as ``Kinematics.angular_rates`` (also for the closures)."""
        kin = self.kin
        q = x[None, :]
        jacs = {}
        poses = {}
        for k, frame in enumerate(self.frames):
            poses[k], jacs[k] = frame.evaluate(q)
        ee_pose, ee_jac = kin.frames[kin.ee].evaluate(q)
        jacs[-1] = ee_jac
        jacs = kin.angular_rates(jacs)
        grad = np.zeros(kin.n)
        for k, px, py, pz, mass in self.masses:
            T, J = poses[int(k)][0], jacs[int(k)][0]
            arm = T[:3, :3] @ np.array([px, py, pz])  # from the frame's origin, world axes
            # A point's velocity is v + ω × r: the rows of J's translation minus [r]×·ω.
            Jp = J[:3] - skew(arm) @ J[3:]
            grad -= mass * (self.gravity @ Jp)
        if payload:
            grad -= payload * (self.gravity @ jacs[-1][0][:3])
        return grad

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
