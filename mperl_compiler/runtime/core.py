"""Kinematics and solvers of a generated controller, as ordinary tested Python.

This file is inlined verbatim into every generated ``<module>.py`` (and imported by the
compiler for its own analysis), so it imports nothing but the standard library and numpy and
nothing from the rest of the compiler.

The model it runs is plain data (``MODEL``, a dict of lists and floats emitted by the
compiler):

* ``variables``: every dynamic parameter (and the extra passive parameters of generic meeting
  vertices): name, role (actuated / sensed / passive / measured), bounds, unit;
* ``frames``: each frame of interest (the end effector, every arrival at a meeting vertex) as
  a product ``M0 · op1(q) · M1 · op2(q) · ... · Mk`` of constant 4x4 matrices and elementary
  motions ``(kind, axis, variable, coeff, offset)`` -- a rotation or translation along a local
  axis by ``coeff * q[variable] + offset``;
* ``closures``: what two frames must agree on (``pose``, ``position``, ``position+axis``);
* ``plan``: the order in which to solve inverse kinematics block by block.

Frames are evaluated for a batch of configurations at once (``q`` of shape ``(B, n)``), so a
workspace grid is one call; the Jacobian is geometric (twist of the frame origin in the
world, rows vx vy vz wx wy wz) and exact.
"""

from __future__ import annotations

import functools
import math

import numpy as np

ROT, TRANS = 0, 1
MAX_STEP = 2.0  # largest change of one variable in one solver step (rad or m)
# Precision of the intermediate steps when the passive joints follow the motors: they only
# have to stay on the mechanism's branch (the last step is solved to the model's tolerance).
FOLLOW_TOL = 1e-6

# Two end-effector poses are the same where no entry of their matrices differs by this much
# (solutions of the same target, a followed pose against a solved one).
SAME_POSE = 1e-7

# Once a target is found reachable in another assembly mode only, this many more starts look
# for a solution in the current one (each is checked by following the motors: slow where
# the closures have no closed form), then ``Unreachable`` says so.
OTHER_MODE_TRIES = 8

# A serial arm's IK solution this far from the current configuration (joint-space norm,
# radians and metres) makes ``solve_target`` look for a nearer one.
NEAR = 0.5


# --------------------------------------------------------------------------- errors
class MperlError(Exception):
    """Base of every error the controller raises."""


class Unreachable(MperlError):
    """No configuration inside the joint limits reaches the target."""

    def __init__(self, message: str, residual: float = math.inf):
        super().__init__(message)
        self.residual = residual


class LimitError(MperlError, ValueError):
    """An actuator value given to ``forward``/``actuate`` lies outside its limits."""


class AssemblyError(MperlError):
    """The mechanism cannot be assembled with the given actuator values."""

    def __init__(self, message: str, residual: float = math.inf):
        super().__init__(message)
        self.residual = residual


class SingularityError(MperlError):
    """A motion passes through or too near a singular configuration."""


class ArgumentError(MperlError, TypeError, ValueError):
    """An argument of the wrong kind or shape: a target that is not a point or a 4x4 pose,
    actuator values that are not a mapping of names to numbers, a bad ``steps`` or
    ``solver``.  (Also a ``TypeError`` and a ``ValueError``, as Python's own would be.)"""


class ParameterError(MperlError, KeyError):
    """A parameter name that the robot does not have."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


# --------------------------------------------------------------------------- rotations
def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """``R_z(yaw)·R_y(pitch)·R_x(roll)`` (the contract's order)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def pose_matrix(position, rpy=(0.0, 0.0, 0.0)) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rpy_matrix(*rpy)
    T[:3, 3] = position
    return T


def rotvec(R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis × angle) of rotation matrices ``R`` of shape ``(..., 3, 3)``."""
    skew = np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]],
        axis=-1,
    )
    cos = np.clip((np.trace(R, axis1=-2, axis2=-1) - 1.0) * 0.5, -1.0, 1.0)
    sin = 0.5 * np.linalg.norm(skew, axis=-1)
    angle = np.arctan2(sin, cos)
    small = sin < 1e-7
    scale = np.where(small, 0.5 + angle**2 / 12.0, angle / (2.0 * np.where(small, 1.0, sin)))
    out = skew * scale[..., None]
    near_pi = small & (cos < 0)
    if np.any(near_pi):  # angle ≈ π: the axis comes from R + I = 2·u·uᵀ
        flat_R, flat_out = R.reshape(-1, 3, 3), out.reshape(-1, 3)
        flat_skew, flat_angle = skew.reshape(-1, 3), angle.reshape(-1)
        for i in np.flatnonzero(near_pi.ravel()):
            S = flat_R[i] + np.eye(3)
            u = S[:, int(np.argmax(np.diagonal(S)))]
            u = u / np.linalg.norm(u)
            if u @ flat_skew[i] < 0:
                u = -u
            flat_out[i] = u * flat_angle[i]
        out = flat_out.reshape(out.shape)
    return out


def axis_angle_matrix(v: np.ndarray) -> np.ndarray:
    """The rotation matrix of rotation vector ``v`` (Rodrigues' formula, in plain floats:
    it runs in every Newton step)."""
    x, y, z = float(v[0]), float(v[1]), float(v[2])
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < 1e-12:
        return np.eye(3)
    s, c = math.sin(angle), 1.0 - math.cos(angle)
    x, y, z = x / angle, y / angle, z / angle
    return np.array(
        (
            (1.0 - c * (y * y + z * z), c * x * y - s * z, c * x * z + s * y),
            (c * x * y + s * z, 1.0 - c * (x * x + z * z), c * y * z - s * x),
            (c * x * z - s * y, c * y * z + s * x, 1.0 - c * (x * x + y * y)),
        )
    )


def log_error(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation vector ``e`` of one rotation matrix and the inverse left Jacobian
    ``J_l⁻¹(e)``: for ``R(t) = exp([ω t]) R``, ``de/dt = J_l⁻¹(e)·ω``, so Gauss–Newton on a
    rotation error with the geometric Jacobian converges quadratically."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    cos = max(-1.0, min(1.0, (tr - 1.0) * 0.5))
    sx, sy, sz = R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]
    sin = 0.5 * math.sqrt(sx * sx + sy * sy + sz * sz)
    angle = math.atan2(sin, cos)
    if sin < 1e-7 and cos < 0:  # angle ≈ π: no usable derivative direction; plain log
        return rotvec(R[None])[0], np.eye(3)
    scale = 0.5 + angle * angle / 12.0 if sin < 1e-7 else angle / (2.0 * sin)
    e = np.array((sx * scale, sy * scale, sz * scale))
    P = np.array(((0.0, -e[2], e[1]), (e[2], 0.0, -e[0]), (-e[1], e[0], 0.0)))
    if angle < 1e-6:
        k = 1.0 / 12.0
    elif math.pi - angle < 1e-3:
        return e, np.eye(3)
    else:
        k = 1.0 / angle**2 - (1.0 + cos) / (2.0 * angle * sin)
    return e, np.eye(3) - 0.5 * P + k * (P @ P)


def _rotation_error(Ra: np.ndarray, Rb: np.ndarray, Jw: np.ndarray):
    """Error ``log(Ra·Rbᵀ)`` (batch) and its Jacobian from the angular-velocity rows ``Jw``
    (the difference of the two frames' ``ω`` rows)."""
    M = Ra @ np.swapaxes(Rb, 1, 2)
    if M.shape[0] == 1:
        e, Jinv = log_error(M[0])
        return e[None], (Jinv @ Jw[0])[None]
    return rotvec(M), Jw


# --------------------------------------------------------------------------- frames
class KinematicFrame:
    """A frame as a product of constant matrices and elementary motions (see module doc)."""

    def __init__(self, data: dict, n: int):
        self.name: str = data["name"]
        self.consts = [np.asarray(m, dtype=float) for m in data["consts"]]
        self.ops = [tuple(op) for op in data["ops"]]
        self.n = n
        self.variables = sorted({int(op[2]) for op in self.ops})
        # Skip multiplying by identities: most constants between joint ops are identity.
        self._identity = [bool(np.allclose(m, np.eye(4), atol=0.0)) for m in self.consts]
        # Generated straight-line code for one configuration (see model/symbolic.py).
        self.fast = None

    def evaluate(self, q: np.ndarray, jacobian: bool = True):
        """Pose ``(B, 4, 4)`` and Jacobian ``(B, 6, n)`` at configurations ``q`` ``(B, n)``."""
        B = q.shape[0]
        if B == 1 and self.fast is not None:
            return self._evaluate_fast(q[0], jacobian)
        T = np.broadcast_to(self.consts[0], (B, 4, 4)).copy()
        records = []
        for k, (kind, axis, var, coeff, offset) in enumerate(self.ops):
            value = coeff * q[:, var] + offset
            if kind == ROT:
                a, b = (axis + 1) % 3, (axis + 2) % 3
                if jacobian:
                    records.append((ROT, var, coeff, T[:, :3, axis].copy(), T[:, :3, 3].copy()))
                c, s = np.cos(value)[:, None], np.sin(value)[:, None]
                ca, cb = T[:, :3, a].copy(), T[:, :3, b]
                T[:, :3, a] = c * ca + s * cb
                T[:, :3, b] = c * cb - s * ca
            else:
                if jacobian:
                    records.append((TRANS, var, coeff, T[:, :3, axis].copy(), None))
                T[:, :3, 3] += value[:, None] * T[:, :3, axis]
            if not self._identity[k + 1]:
                T = T @ self.consts[k + 1]
        if not jacobian:
            return T, None
        J = np.zeros((B, 6, self.n))
        p = T[:, :3, 3]
        for kind, var, coeff, w, origin in records:
            if kind == ROT:
                J[:, :3, var] += coeff * np.cross(w, p - origin)
                J[:, 3:, var] += coeff * w
            else:
                J[:, :3, var] += coeff * w
        return T, J

    def _evaluate_fast(self, q: np.ndarray, jacobian: bool):
        p, R, columns = self.fast(q.tolist())
        T = np.empty((1, 4, 4))
        T[0, :3, :3] = np.reshape(R, (3, 3))
        T[0, :3, 3] = p
        T[0, 3] = (0.0, 0.0, 0.0, 1.0)
        if not jacobian:
            return T, None
        J = np.zeros((1, 6, self.n))
        if columns:
            cols = np.array(columns, dtype=float)
            J[0][:, cols[:, 0].astype(int)] = cols[:, 1:].T
        return T, J


def _skew_apply(v: np.ndarray, J: np.ndarray) -> np.ndarray:
    """``[v]× · J`` for ``v (B,3)`` and ``J (B,3,n)`` (written out: ``np.cross`` with axis
    arguments costs more than the whole product here)."""
    vx, vy, vz = v[:, 0, None], v[:, 1, None], v[:, 2, None]
    Jx, Jy, Jz = J[:, 0], J[:, 1], J[:, 2]
    return np.stack([vy * Jz - vz * Jy, vz * Jx - vx * Jz, vx * Jy - vy * Jx], axis=1)


class Closure:
    """Two frames that must agree on a pose, a position, or a position and one axis."""

    SIZES = {"pose": 6, "position": 3, "position+axis": 6}

    def __init__(self, data: dict):
        self.kind: str = data["kind"]
        self.a: int = data["a"]
        self.b: int = data["b"]
        self.axis: int = data.get("axis", 2)
        self.vertex: str = data["vertex"]
        self.size = self.SIZES[self.kind]

    def residual(self, poses, jacs):
        Ta, Tb = poses[self.a], poses[self.b]
        Ja, Jb = jacs[self.a], jacs[self.b]
        r_pos = Ta[:, :3, 3] - Tb[:, :3, 3]
        J_pos = Ja[:, :3] - Jb[:, :3]
        if self.kind == "position":
            return r_pos, J_pos
        if self.kind == "pose":
            r_rot, J_rot = _rotation_error(Ta[:, :3, :3], Tb[:, :3, :3], Ja[:, 3:] - Jb[:, 3:])
            return np.concatenate([r_pos, r_rot], 1), np.concatenate([J_pos, J_rot], 1)
        za, zb = Ta[:, :3, self.axis], Tb[:, :3, self.axis]
        J_axis = -_skew_apply(za, Ja[:, 3:]) + _skew_apply(zb, Jb[:, 3:])
        return np.concatenate([r_pos, za - zb], 1), np.concatenate([J_pos, J_axis], 1)

    def mismatch(self, poses) -> np.ndarray:
        """Per configuration, the largest difference of the compared entries of the two
        poses (B, 4, 4) (no Jacobians)."""
        Ta, Tb = poses[self.a], poses[self.b]
        gap = np.abs(Ta[:, :3, 3] - Tb[:, :3, 3]).max(1)
        if self.kind == "pose":
            return np.maximum(gap, np.abs(Ta[:, :3, :3] - Tb[:, :3, :3]).max((1, 2)))
        if self.kind == "position+axis":
            return np.maximum(gap, np.abs(Ta[:, :3, self.axis] - Tb[:, :3, self.axis]).max(1))
        return gap


def task_residual(T: np.ndarray, J: np.ndarray, target: np.ndarray):
    """End-effector error against a 3-vector (position) or a 4x4 (pose) target."""
    if target.shape == (3,):
        return T[:, :3, 3] - target, J[:, :3]
    Rt = np.broadcast_to(target[:3, :3], T[:, :3, :3].shape)
    r_rot, J_rot = _rotation_error(T[:, :3, :3], Rt, J[:, 3:])
    return np.concatenate([T[:, :3, 3] - target[:3, 3], r_rot], 1), np.concatenate(
        [J[:, :3], J_rot], 1
    )


# --------------------------------------------------------------------------- solver
def solve_least_squares(
    fun,
    x0: np.ndarray,
    unknowns: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    periodic: np.ndarray,
    tol: float = 1e-10,
    max_iter: int = 60,
):
    """Bounded Levenberg–Marquardt on ``fun(x) -> (r, J)`` over the ``unknowns`` of ``x``.

    Steps are bounded, not clamped after the fact: a variable at a bound whose descent
    direction points outward is held there and the step is re-solved for the others.
    Periodic angles (range ≥ 2π) wrap instead.  Returns ``(x, max |r|, converged)``.
    """
    x = x0.copy()
    idx = np.asarray(unknowns, dtype=int)
    lo_u, hi_u, per_u = lo[idx], hi[idx], periodic[idx]
    r, J = fun(x)
    J = J[:, idx]
    cost = float(r @ r)
    lam = 1e-6
    for _ in range(max_iter):
        err = float(np.max(np.abs(r))) if r.size else 0.0
        if err < tol:
            return x, err, True
        g = J.T @ r
        xu = x[idx]
        # A variable at a bound whose descent direction points outward is held there.
        free = per_u | ~(((xu <= lo_u) & (g > 0)) | ((xu >= hi_u) & (g < 0)))
        A = J[:, free]
        H = A.T @ A
        d = np.diag(H).copy()
        rhs = A.T @ r
        accepted = False
        for _attempt in range(10):
            H[np.diag_indices(d.size)] = d + lam * (1.0 + d)
            try:
                step = np.linalg.solve(H, -rhs)
            except np.linalg.LinAlgError:
                lam *= 10.0
                continue
            biggest = float(np.max(np.abs(step))) if step.size else 0.0
            if biggest > MAX_STEP:  # a trust region: linearisations do not hold further
                step = step * (MAX_STEP / biggest)
            new = xu.copy()
            new[free] += step
            # The step ends at the bounds: the iterate never leaves the box.
            # (a full turn, not the whole range: a range of two turns has a period of one)
            new = np.where(per_u, lo_u + np.mod(new - lo_u, 2 * math.pi), np.clip(new, lo_u, hi_u))
            trial = x.copy()
            trial[idx] = new
            r_new, J_new = fun(trial)
            cost_new = float(r_new @ r_new)
            if cost_new < cost:
                x, r, J, cost = trial, r_new, J_new[:, idx], cost_new
                lam = max(lam / 5.0, 1e-12)
                accepted = True
                break
            lam *= 6.0
            if lam > 1e8:
                break
        if not accepted:
            break
    err = float(np.max(np.abs(r))) if r.size else 0.0
    return x, err, err < tol


def _null_space(A: np.ndarray, rcond: float = 1e-10) -> np.ndarray:
    """An orthonormal basis (columns) of ``A``'s null space, from its SVD; a singular value
    counts where it exceeds ``rcond`` times the largest or 1, whichever is more."""
    _, s, Vt = np.linalg.svd(A)
    rank = int(np.sum(s > rcond * max(float(s[0]), 1.0))) if s.size else 0
    return Vt[rank:].T


def continuation(state, a0: np.ndarray, a1: np.ndarray, span: np.ndarray, step, max_steps=12):
    """Move actuator values from ``a0`` to ``a1`` in steps of at most 15 % of their ``span``,
    ``step(state, values, last) -> (state, ok)`` carrying the mechanism along (``last``: the
    final step, which must be solved to full precision; the ones before only have to stay on
    the branch); a step that fails is halved (and grows back after a success).  Returns
    ``(state, ok)``: ``ok`` False when the steps become 64 times finer than planned, i.e. the
    motors cannot take it there."""
    n = int(min(max_steps, max(1, math.ceil(float(np.max(np.abs(a1 - a0) / (0.15 * span)))))))
    done, h = 0.0, 1.0 / n
    while done < 1.0 - 1e-12:
        h = min(h, 1.0 - done)
        last = done + h >= 1.0 - 1e-12
        trial, ok = step(state, a1 if last else a0 + (a1 - a0) * (done + h), last)
        if ok:
            state, done, h = trial, done + h, min(2.0 * h, 1.0 / n)
        else:
            h *= 0.5
            if h < 1.0 / (64 * n):
                return state, False
    return state, True


class Kinematics:
    """Frames, closures and solvers of one robot (everything but devices and state)."""

    def __init__(self, model: dict, fast_frames=()):
        self.model = model
        self.variables = model["variables"]
        self.names = [v["name"] for v in self.variables]
        self.index = {name: i for i, name in enumerate(self.names)}
        self.n = len(self.variables)
        self.lo = np.array([v["lo"] for v in self.variables], dtype=float)
        self.hi = np.array([v["hi"] for v in self.variables], dtype=float)
        self.periodic = np.array(  # a screw's angle never wraps ("periodic": False)
            [
                v.get("periodic", True)
                and v["unit"] == "rad"
                and v["hi"] - v["lo"] >= 2 * math.pi - 1e-9
                for v in self.variables
            ]
        )
        roles = [v["role"] for v in self.variables]
        self.actuated = np.array([i for i, r in enumerate(roles) if r == "actuated"], dtype=int)
        self.solvable = np.array([i for i, r in enumerate(roles) if r != "measured"], dtype=int)
        self.passive = np.array(
            [i for i, r in enumerate(roles) if r in ("passive", "sensed")], dtype=int
        )
        self.frames = [KinematicFrame(f, self.n) for f in model["frames"]]
        for frame, fast in zip(self.frames, fast_frames):
            frame.fast = fast
        self.closures = [Closure(c) for c in model["closures"]]
        # Passive ball joints (a ``Spherical``, a cable's ends): their variables' indices.
        passive = set(self.passive.tolist())
        self.balls = np.array(
            [b for b in model.get("balls", ()) if passive.issuperset(b)], dtype=int
        ).reshape(-1, 3)
        # Passive joints that no closure ties to the actuators (a free tip joint, the elbow of
        # an under-actuated arm) are not steered by anything: inverse kinematics must not
        # move them, or it would reach targets the motors cannot.
        tied = {v for c in self.closures for k in (c.a, c.b) for v in self.frames[k].variables}
        free = {int(i) for i in self.passive if int(i) not in tied}
        # Nor the motors of a tool beyond the end effector (a gripper's): ``actuate`` alone
        # drives them.
        tools = set(model.get("tools", ()))
        free |= {i for i, name in enumerate(self.names) if name in tools}
        self.steerable = np.array([i for i in self.solvable if int(i) not in free], dtype=int)
        self._steerable_set = {int(i) for i in self.steerable}
        self.ee = model["end_effector"]
        self.plan = model["plan"]
        self.task_rows = np.asarray(model["task_rows"], dtype=int)
        # The end effector's freedoms (None: as many as the task Jacobian can have).
        self.dof = model.get("dof")
        # Actuators that move the end effector (not a tool's): the columns of
        # ``actuator_jacobian`` that measure the distance to a singularity.
        self.task_actuators = np.array(
            [k for k, i in enumerate(self.actuated) if self.names[i] not in tools], dtype=int
        )
        self.idle = int(model.get("idle", 0))
        self.tol = float(model.get("tolerance", 1e-10))
        self.solver = "lm"  # or "ccd": cyclic coordinate descent on the end-effector chain
        self.redundant = bool(model.get("redundant_actuation", False))
        self.legs = None  # closed-form legs (runtime/legs.py) where the robot has them
        if model.get("legs"):
            # inline: strip-begin
            from .legs import DistanceLegs

            # inline: strip-end
            self.legs = DistanceLegs(model["legs"], self)
        elif model.get("points"):
            # inline: strip-begin
            from .legs import PointLegs

            # inline: strip-end
            self.legs = PointLegs(model["points"], self)
        elif model.get("cranks"):
            # inline: strip-begin
            from .legs import CrankLegs

            # inline: strip-end
            self.legs = CrankLegs(model["cranks"], self)
        self._memo = None  # (a configuration's bytes, its pose, its legs' side): ``_here``
        self.ur_arm = None  # closed-form UR-type 6R arm (runtime/analytic6r.py)
        if model.get("ur_arm"):
            # inline: strip-begin
            from .analytic6r import URArm

            # inline: strip-end
            self.ur_arm = URArm(model["ur_arm"], self)
        # A serial arm whose end effector only steerable joints move: the fast numeric solver
        # (runtime/serial.py) instead of the general block solver.
        self.serial = None
        if (
            not self.closures
            and self.legs is None
            and self.frames[self.ee].variables
            and self._steerable_set.issuperset(self.frames[self.ee].variables)
        ):
            # inline: strip-begin
            from .serial import SerialArm

            # inline: strip-end
            self.serial = SerialArm(self)

    # ---- evaluation
    def evaluate(self, q: np.ndarray, frames=None, jacobian: bool = True):
        """Poses and Jacobians of the frames (all by default) at ``q`` of shape ``(B, n)``."""
        poses: dict[int, np.ndarray] = {}
        jacs: dict[int, np.ndarray] = {}
        for k in range(len(self.frames)) if frames is None else frames:
            poses[k], jacs[k] = self.frames[k].evaluate(q, jacobian)
        return poses, jacs

    def pose(self, x: np.ndarray) -> np.ndarray:
        return self.frames[self.ee].evaluate(x[None, :], jacobian=False)[0][0]

    def residual(self, x: np.ndarray, closures, target=None):
        """Stacked residual and Jacobian of the task (if ``target``) and ``closures``."""
        frames = {c.a for c in closures} | {c.b for c in closures}
        if target is not None:
            frames.add(self.ee)
        poses, jacs = self.evaluate(x[None, :], sorted(frames))
        rs, Js = [], []
        if target is not None:
            r, J = task_residual(poses[self.ee], jacs[self.ee], target)
            rs.append(r[0])
            Js.append(J[0])
        for c in closures:
            r, J = c.residual(poses, jacs)
            rs.append(r[0])
            Js.append(J[0])
        if not rs:
            return np.zeros(0), np.zeros((0, self.n))
        return np.concatenate(rs), np.concatenate(Js)

    def mismatch(self, x: np.ndarray, target: np.ndarray | None = None) -> float:
        """``mismatch_many`` of one configuration."""
        return float(self.mismatch_many(x[None], None if target is None else target[None])[0])

    def mismatch_many(self, X: np.ndarray, targets: np.ndarray | None = None) -> np.ndarray:
        """How far each configuration of ``X`` (B, n) is from meeting every closure (and its
        target, (B, 3) or (B, 4, 4)), from the poses alone (largest difference of the
        compared matrix entries): a cheap check of solutions."""
        frames = {c.a for c in self.closures} | {c.b for c in self.closures}
        if targets is not None:
            frames.add(self.ee)
        poses, _ = self.evaluate(X, sorted(frames), jacobian=False)
        worst = np.zeros(len(X))
        if targets is not None:
            T = poses[self.ee]
            if targets.shape[1:] == (3,):
                worst = np.abs(T[:, :3, 3] - targets).max(1)
            else:
                worst = np.abs(T[:, :3] - targets[:, :3]).max((1, 2))
        for c in self.closures:
            worst = np.maximum(worst, c.mismatch(poses))
        return worst

    def closure_error(self, x: np.ndarray) -> float:
        if not self.closures:
            return 0.0
        r, _ = self.residual(x, self.closures)
        return float(np.max(np.abs(r)))

    def project(self, x: np.ndarray) -> tuple[np.ndarray, bool]:
        """The assembled configuration nearest ``x`` (every solvable variable free): what a
        perturbed configuration snaps back to.  Used to sample the mechanism's motions."""
        if not self.closures:
            return x, True
        fun = functools.partial(self.residual, closures=self.closures)
        x, _, ok = solve_least_squares(fun, x, self.solvable, self.lo, self.hi, self.periodic)
        return x, ok

    # ---- forward kinematics: passive parameters from the actuators
    def assemble(
        self,
        x0: np.ndarray,
        rng: np.random.Generator,
        restarts: int = 8,
        tol: float | None = None,
        platform: np.ndarray | None = None,
        closed_form: bool = True,
    ):
        """Solve the passive parameters of ``x0`` (actuators fixed), nearest ``x0`` first, to
        ``tol`` (the model's tolerance by default); closed-form legs (unless not
        ``closed_form``) start their Newton from ``platform`` (a pose; by default ``x0``'s
        end-effector pose), the closure solver where they do not settle it."""
        tol = self.tol if tol is None else tol
        if not self.closures or self.passive.size == 0:
            err = self.closure_error(x0)
            return x0, err, err < 1e-7
        if self.legs is not None and closed_form:
            start = self.pose(x0) if platform is None else platform
            T, err, ok = self.legs.forward(start, x0[self.legs.actuators], tol)
            x = self._legs_at(T, x0) if ok else None
            if x is not None:
                return x, err, True
        fun = functools.partial(self.residual, closures=self.closures)
        best = (x0, math.inf, False)
        for attempt in range(restarts + 1):
            start = x0.copy()
            if attempt:
                start[self.passive] = self._random(rng)[self.passive]
            x, err, ok = solve_least_squares(
                fun, start, self.passive, self.lo, self.hi, self.periodic, tol
            )
            if ok:
                return x, err, True
            if err < best[1]:
                best = (x, err, False)
        return best

    def follow(self, x: np.ndarray, target: np.ndarray, rng, max_steps: int = 12):
        """Assemble ``target``'s actuator values by moving there from ``x`` in small steps,
        the passive joints following (as the real mechanism does when its motors turn), so
        the assembly mode is the one the robot actually ends up in.  A step that cannot be
        assembled is halved; never a random restart, which could land in another mode."""
        if not self.closures or self.passive.size == 0 or self.redundant:
            # Redundant actuation (8 cables, 6 freedoms): values between two assemblies do
            # not assemble, so there is no path to follow; solve from here at once (closed-
            # form legs from the current platform pose: ``target``'s own end-effector pose
            # mixes its new lengths with the old angles).
            platform = self.pose(x) if self.legs is not None else None
            return self.assemble(target, rng, restarts=0, platform=platform)
        if self.legs is not None:  # closed-form legs: follow the platform pose, then solve once
            act = self.legs.actuators
            T = self._follow_pose(*self._here(x), x[act], target[act])
            start = x.copy()
            start[act] = target[act]
            solved = self._legs_at(T, start) if T is not None else None
            if solved is not None:
                return solved, 0.0, True
            if self.legs.exact:
                return x, math.inf, False
        act = self.actuated
        span = np.where(np.isfinite(self.hi - self.lo), self.hi - self.lo, 1.0)[act]

        legs = self.legs

        def step(current, values, last):
            start = current.copy()
            start[act] = values
            trial, _, ok = self.assemble(start, rng, 0, self.tol if last else FOLLOW_TOL)
            if ok and legs is not None:  # not across the legs' singularities (``_follow_pose``)
                before = legs.side(self.pose(current), current[legs.actuators])
                ok = not before or legs.side(self.pose(trial), trial[legs.actuators]) == before
            return trial, ok

        current, ok = continuation(x, x[act], target[act], span, step, max_steps)
        return current, (0.0 if ok else math.inf), ok

    def forward_pose(self, x: np.ndarray, target: np.ndarray, rng):
        """``follow``'s end-effector pose alone, ``(T, err, ok)``: where closed-form legs
        fix the whole pose and their angles all turn freely (none can leave its limits,
        no slide can shrink to nothing), the platform pose followed is the answer, without
        solving every angle of every leg.  (Point legs do not: the end effector's turn
        comes from the angles.)"""
        legs = self.legs
        if legs is not None and legs.exact and legs.posed and legs.free:
            act = legs.actuators
            T = self._follow_pose(*self._here(x), x[act], target[act])
            if T is not None:
                return T, 0.0, True
            if not self.redundant:  # (a redundant one's ``follow`` goes on to the closures)
                return self.pose(x), math.inf, False
        y, err, ok = self.follow(x, target, rng)
        return self.pose(y), err, ok

    # ---- inverse kinematics
    def solve_actuators(self, x0: np.ndarray, target: np.ndarray) -> np.ndarray | None:
        """The closed-form legs' answer for ``target`` (in ``x0``: the actuator values, and
        where those suffice (``values_suffice``) the other variables left as they are), in
        the working mode nearest ``x0``.  It does not follow the motors there from ``x0``
        (``solve_target`` does, for ``move``): a target fixes every leg, so there is no other
        assembly of it to be in, only the question of the way there.  None where the legs
        do not answer, or where ``target`` lies across a singularity from ``x0``
        (``_across``): then ``solve_target`` decides, and explains."""
        x, across = self._closed_form(x0, target)
        return None if across else x

    def lies_across(self, x0: np.ndarray, target: np.ndarray) -> bool:
        """Whether the closed-form legs reach ``target`` only on the other side of their
        singularities from ``x0`` (``solve_actuators`` refuses it for that)."""
        x, across = self._closed_form(x0, target)
        return x is not None and across

    def _closed_form(self, x0: np.ndarray, target: np.ndarray):
        """``solve_actuators``' answer before the side check, and whether it lies across."""
        legs = self.legs
        if legs is None or self.solver != "lm" or not (legs.posed or target.shape == (3,)):
            return None, False
        T = self._target_pose(x0, target)
        if legs.values_suffice and (legs.exact or target.shape == (3,)):
            values, side = legs.actuator_values(T, x0)
            if values is None:
                return None, False
            x = x0.copy()
            x[legs.actuators] = values
        else:
            x = legs.solve(T, x0)
            if not self._legs_reach(x, target):
                return None, False
            side = legs.side(T, x[legs.actuators])
        return x, bool(self._across(x0, side))

    def _across(self, x0: np.ndarray, sides):
        """Per configuration of the closed-form legs with these ``sides`` (theirs, of B
        configurations, or one's ``side``): whether it lies on another side of the legs'
        singularities than ``x0`` (or on one), so that no motion of the motors reaches it
        from ``x0`` without passing a singularity.  None (the legs cannot tell): False."""
        if sides is None:
            return np.array(False)
        here = self._here(x0)[1]
        return (sides != here) | (sides == 0.0)

    def _here(self, x0: np.ndarray):
        """``x0``'s end-effector pose and (with closed-form legs) their ``sides`` there, kept
        while ``x0`` is the configuration asked about (a robot's current state); copies."""
        key, memo = x0.tobytes(), self._memo  # (read once: another thread may replace it)
        if memo is None or memo[0] != key:
            T = self.pose(x0)
            side = None if self.legs is None else self.legs.side(T, x0[self.legs.actuators])
            memo = self._memo = (key, T, side)
        return memo[1].copy(), memo[2]

    def solve_target(
        self, x0: np.ndarray, target: np.ndarray, rng, restarts: int = 30, same_mode: bool = True
    ):
        """All solvable variables reaching ``target``; the solution nearest ``x0`` first.

        For a closed mechanism a solution is preferred whose actuator values, assembled from
        ``x0`` (what ``forward``/``actuate`` do), give that same configuration back: one in
        the current assembly mode, reachable without passing a singularity."""
        if self.ur_arm is not None and self.solver == "lm":  # closed form (no closures)
            x = self.ur_arm.solve(target, x0)
            if x is not None:
                return x, 0.0, True
        if self.serial is not None and self.solver == "lm":
            return self.serial.solve(x0, target, restarts)
        beyond = getattr(self.legs, "beyond", None)
        if beyond is not None and target.shape == (3,) and self.solver == "lm":
            gap = beyond(target)
            if gap > 0.0:  # outside a leg's reach whatever the orientation: no search
                return x0, gap, False
        if self.legs is not None and (self.legs.posed or target.shape == (3,)):
            x = self._solve_legs(x0, target, same_mode)
            if x is not None:
                return x, 0.0, True
            if self.legs.exact and target.shape == (4, 4):
                # A pose has one set of leg values: if they exist, they are in another mode
                # (and a search would find them again, slowly).
                other = self.legs.solve(target, x0)
                if other is not None:
                    return other, 0.0, False
        best = (x0, math.inf)
        other_mode, seen = None, 0
        for attempt in range(restarts + 1):
            if other_mode is not None:
                seen += 1
                if seen > OTHER_MODE_TRIES:
                    break
            if attempt == 0:
                start = x0
            elif other_mode is not None:  # the current mode's solution lies nearer x0
                start = self._random_near(rng, x0, 0.05 * seen)
            else:
                start = self._random(rng, x0)
            x, err, ok = self._solve_planned(start, target)
            if not ok:
                x, err, ok = self._solve_joint(x if err < math.inf else start, target)
            if ok:
                if not same_mode or self._same_assembly(x0, x, rng):
                    if not self.closures:
                        x = self._nearer(x0, x, target, rng)
                    return x, err, True
                other_mode = x
            else:
                miss = self.miss(x, target, err)
                if miss < best[1]:
                    best = (x, miss)
        if other_mode is not None:
            # Reachable only in another assembly mode: the actuators cannot take the mechanism
            # there from here without passing a singularity, so it is not reachable from here.
            return other_mode, 0.0, False
        return best[0], best[1], False

    def solve_targets(
        self,
        x0: np.ndarray,
        targets: np.ndarray,
        rng,
        one_by_one: bool = True,
        actuators_only: bool = False,
        follow: bool = True,
    ):
        """``solve_target`` from ``x0`` for every one of ``targets`` (B, 3) or (B, 4, 4): the
        configurations (B, n) and a mask of the reached ones.  A platform robot's
        closed-form legs, and the following of its motors that checks the assembly mode, run
        for all targets at once; whatever that does not settle is solved one by one (unless
        not ``one_by_one``: then it is left unreached).  With ``actuators_only``, where the
        legs' lengths suffice, the other variables of the reached ones may be left as in
        ``x0``.  Without ``follow``, the closed-form legs' answers are not followed from
        ``x0`` (as ``solve_actuators``: only those across a singularity from it are
        refused there, and left to ``solve_target``)."""
        X = np.repeat(x0[None], len(targets), axis=0)
        ok = np.zeros(len(targets), dtype=bool)
        legs = self.legs
        if (
            getattr(legs, "batched", False)
            and (legs.posed or targets.shape[1:] == (3,))
            and self.solver == "lm"
            and len(targets)
        ):
            T = targets
            if targets.shape[1:] == (3,):  # a point keeps the current orientation
                T = np.repeat(self.pose(x0)[None], len(targets), axis=0)
                T[:, :3, 3] = targets
            poses = None  # (the solutions' end-effector poses, where ``X`` lacks angles)
            if actuators_only and legs.values_suffice and hasattr(legs, "lengths_many"):
                X[:, legs.actuators], ok = legs.lengths_many(T)
                poses = T
            else:
                X, ok = legs.solve_many(T, x0)
                ok[ok] = self._legs_reach_many(X[ok], targets[ok])
            if not follow and ok.any():
                ok[ok] = ~self._across(x0, legs.sides(T[ok], X[ok][:, legs.actuators]))
            elif ok.any():
                ok[ok] = self._same_assembly_many(x0, X[ok], None if poses is None else poses[ok])
        for b in np.flatnonzero(~ok) if one_by_one else ():
            X[b], _, ok[b] = self.solve_target(x0, targets[b], rng)
        return X, ok

    def _same_assembly_many(self, x0: np.ndarray, X: np.ndarray, poses=None) -> np.ndarray:
        """``_same_assembly`` of closed-form legs for many solutions ``X`` at once (a False
        is only "not shown here": the caller then asks ``_same_assembly`` itself); ``poses``:
        their end-effector poses, where known (else from ``X``)."""
        legs, act, B = self.legs, self.legs.actuators, len(X)
        if B == 0:
            return np.zeros(0, dtype=bool)
        if poses is None:
            poses = self.frames[self.ee].evaluate(X, jacobian=False)[0]
        if self.redundant:  # no path to follow: the pose at once, as ``_same_assembly``
            T0 = np.repeat(self.pose(x0)[None], B, axis=0)
            T, _, ok = legs.forward_many(T0, X[:, act], np.full(B, self.tol))
        else:  # the steps of ``continuation``, taken by every solution together
            a0, a1 = x0[act], X[:, act]
            span = (self.hi - self.lo)[act]
            n = np.ceil(np.max(np.abs(a1 - a0) / (0.15 * span), axis=1))
            n = np.clip(n, 1, 12).astype(int)
            start, side = self._here(x0)  # each step must stay on that side (``_follow_pose``)
            T = np.repeat(start[None], B, axis=0)
            ok = np.ones(B, dtype=bool)
            for k in range(1, int(n.max()) + 1):
                idx = np.flatnonzero(ok & (k <= n))
                last = k == n[idx]
                frac = np.where(last, 1.0, k / n[idx])[:, None]
                lengths = a0 + (a1[idx] - a0) * frac
                tol = np.where(last, self.tol, FOLLOW_TOL)
                T[idx], _, good = legs.forward_many(T[idx], lengths, tol)
                if side:
                    good &= legs.sides(T[idx], lengths) == side
                ok[idx[~good]] = False
        same = np.abs(T[:, :3, 3] - poses[:, :3, 3]).max(1) < SAME_POSE
        if self.task_rows.size != 3:
            same &= np.abs(T[:, :3, :3] - poses[:, :3, :3]).max((1, 2)) < SAME_POSE
        return ok & same

    def _solve_legs(self, x0: np.ndarray, target: np.ndarray, same_mode: bool) -> np.ndarray | None:
        """Closed form for ``_target_pose``."""
        T = self._target_pose(x0, target)
        x = self.legs.solve(T, x0)
        if self._legs_reach(x, target) and (not same_mode or self._same_assembly(x0, x, None)):
            return x
        if same_mode and hasattr(self.legs, "alternatives"):  # another working mode
            for flip in self.legs.alternatives():
                x = self.legs.solve(T, x0, flip)
                if self._legs_reach(x, target) and self._same_assembly(x0, x, None):
                    return x
        return None

    def miss(self, x: np.ndarray, target: np.ndarray, err: float) -> float:
        """How far configuration ``x`` (a solver's best, with the largest residual ``err``)
        is from ``target``: the distance of the end effector's origin from the target point
        (metres) and, for a pose, plus the angle between the orientations (radians); the
        residual itself where ``x`` does not meet its closures (then no pose is reached)."""
        if self.closures and self.closure_error(x) > 1e-6:
            return err
        T = self.pose(x)
        if target.shape == (3,):
            return float(np.linalg.norm(T[:3, 3] - target))
        angle = float(np.linalg.norm(rotvec((T[:3, :3] @ target[:3, :3].T)[None])[0]))
        return float(np.linalg.norm(T[:3, 3] - target[:3, 3])) + angle

    def _legs_reach(self, x: np.ndarray | None, target: np.ndarray) -> bool:
        """Whether the legs' solution ``x`` (None: there is none) reaches ``target``."""
        return x is not None and bool(self._legs_reach_many(x[None], target[None])[0])

    def _legs_reach_many(self, X: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """``_legs_reach`` of solutions ``X`` (B, n): legs that are not exact (crank legs)
        solve a point robot's position, so a 4x4 target's orientation is checked here."""
        if self.legs.exact or targets.shape[1:] == (3,):
            return np.ones(len(X), dtype=bool)
        return self.mismatch_many(X, targets) < SAME_POSE

    def _target_pose(self, x0: np.ndarray, target: np.ndarray) -> np.ndarray:
        """The platform pose for ``target``: a point keeps the current orientation (the
        nearest pose), a 4x4 is one."""
        if target.shape != (3,):
            return target
        T = self._here(x0)[0]
        T[:3, 3] = target
        return T

    def _same_assembly(self, x0: np.ndarray, x: np.ndarray, rng) -> bool:
        if not self.closures or self.passive.size == 0:
            return True
        start = x0.copy()
        start[self.actuated] = x[self.actuated]
        if self.legs is not None:
            # Closed-form legs: follow the platform pose alone (no angles needed to compare).
            act = self.legs.actuators
            T = self._follow_pose(*self._here(x0), x0[act], x[act])
            same = T is not None and self.same_task_pose(T, self.pose(x))
            if not self.redundant:
                if T is not None or self.legs.exact:
                    return same
            elif same or (T is not None and self._legs_at(T, start) is not None):
                return same  # what ``follow`` gives, without solving every leg angle
        rng = rng if rng is not None else np.random.default_rng(0)
        if self.legs is not None and self.redundant:  # the rest of ``follow``
            assembled, _, ok = self.assemble(start, rng, restarts=0, closed_form=False)
        else:
            assembled, _, ok = self.follow(x0, start, rng)
        return ok and self.same_task_pose(self.pose(assembled), self.pose(x))

    def _legs_at(self, T: np.ndarray, start: np.ndarray) -> np.ndarray | None:
        """The closed-form legs' configuration at platform pose ``T`` with ``start``'s
        actuator values (angles nearest ``start``'s), or None if it has other ones."""
        act = self.legs.actuators
        x = self.legs.solve(T, start)
        if x is None or float(np.max(np.abs(x[act] - start[act]))) >= 1e-9:
            return None
        return x

    def _follow_pose(self, T: np.ndarray, side, a0: np.ndarray, a1: np.ndarray):
        """The platform pose reached by changing the leg lengths from ``a0`` to ``a1`` in small
        steps (halved where Newton fails or a step leaves ``side``, the legs' ``sides`` at
        pose ``T``), from pose ``T``; None if it cannot get there.  A redundant robot has no
        path in between (the lengths between two poses fit none): Newton from ``T`` at
        once."""
        if self.redundant:
            pose, _, ok = self.legs.forward(T, a1, self.tol)
            return pose if ok else None

        legs = self.legs

        def step(state, lengths, last):
            # A step that ends on the other side of the legs' singularities (``sides``) has
            # jumped across one: refused, so it is halved (and fails where one is on the way).
            pose, side = state
            trial, _, ok = legs.forward(pose, lengths, self.tol if last else FOLLOW_TOL)
            after = legs.side(trial, lengths) if ok and side else None
            return (trial, after), ok and (not side or after == side)

        span = (self.hi - self.lo)[legs.actuators]
        (T, _), ok = continuation((T, side), a0, a1, span, step)
        return T if ok else None

    def same_task_pose(self, T0: np.ndarray, T1: np.ndarray, tol: float = SAME_POSE) -> bool:
        """Equal where the task looks: the position, and the orientation for pose tasks."""
        if np.max(np.abs(T0[:3, 3] - T1[:3, 3])) >= tol:
            return False
        return self.task_rows.size == 3 or bool(np.max(np.abs(T0[:3, :3] - T1[:3, :3])) < tol)

    def _solve_planned(self, x: np.ndarray, target: np.ndarray, fixed=()):
        """Block by block: the chain to the end effector, then each closure block (the
        variables in ``fixed`` kept as they are in ``x``)."""
        x = x.copy()
        keep = {int(i) for i in fixed}
        for block in self.plan:
            closures = [self.closures[k] for k in block["closures"]]
            t = target if block["task"] else None
            unknowns = [v for v in block["unknowns"] if v in self._steerable_set and v not in keep]
            if block["task"] and self.solver == "ccd":
                x = self._ccd(x, target, unknowns)
            fun = functools.partial(self.residual, closures=closures, target=t)
            x, err, ok = solve_least_squares(
                fun, x, unknowns, self.lo, self.hi, self.periodic, self.tol
            )
            if not ok:
                return x, err, False
        r, _ = self.residual(x, self.closures, target)
        err = float(np.max(np.abs(r)))
        return x, err, err < self.tol * 10

    def _ccd(self, x: np.ndarray, target: np.ndarray, unknowns, sweeps: int = 200) -> np.ndarray:
        """Cyclic coordinate descent (as in the MPERL prototype) on the chain to the end
        effector: joint by joint from the tip, the one motion that best turns the end effector
        towards the target (a rotation's angle in closed form: ``atan2(B, A)`` of the
        weighted position and axis alignments), each kept inside its limits.  The result
        is polished by the Levenberg–Marquardt step that follows, which it rarely needs."""
        frame = self.frames[self.ee]
        order = [op[2] for op in reversed(frame.ops) if op[2] in set(unknowns)]
        order = list(dict.fromkeys(order))
        pose = target.shape == (4, 4)
        pt = target[:3, 3] if pose else target
        x = x.copy()
        for _ in range(sweeps):
            for var in order:
                T, J = frame.evaluate(x[None])
                T, col = T[0], J[0][:, var]
                p = T[:3, 3]
                k = float(np.linalg.norm(col[3:]))
                if k > 1e-12:  # a rotation about the unit axis a, at k radians per unit
                    a = col[3:] / k
                    r = np.cross(col[:3] / k, a)  # lever from the axis, perpendicular to it
                    d = pt - p
                    v = r + d - a * (a @ d)
                    pairs = [(r, v, 1.0)]
                    if pose:
                        w = max(float(r @ r), 1e-2)  # orientation weighed like the lever
                        pairs += [(T[:3, i], target[:3, i], w) for i in range(3)]
                    A = sum(wt * (vv @ u - (vv @ a) * (u @ a)) for u, vv, wt in pairs)
                    B = sum(wt * (a @ np.cross(u, vv)) for u, vv, wt in pairs)
                    value = x[var] + math.atan2(B, A) / k
                else:  # a slide along the unit axis
                    k = float(np.linalg.norm(col[:3]))
                    if k < 1e-12:
                        continue
                    value = x[var] + (col[:3] / k) @ (pt - p) / k
                if self.periodic[var]:
                    value = self.lo[var] + (value - self.lo[var]) % (self.hi[var] - self.lo[var])
                x[var] = min(max(value, self.lo[var]), self.hi[var])
            r, _ = self.residual(x, [], target)
            if float(np.max(np.abs(r))) < self.tol:
                break
        return x

    def _solve_joint(self, x: np.ndarray, target: np.ndarray):
        fun = functools.partial(self.residual, closures=self.closures, target=target)
        return solve_least_squares(
            fun, x, self.steerable, self.lo, self.hi, self.periodic, self.tol, max_iter=150
        )

    def _distance(self, x0: np.ndarray, x: np.ndarray) -> float:
        """Joint-space distance over the steerable variables: the travel, the short way
        only across the ends of a range of exactly one turn (where both ends are one angle;
        a joint spanning two turns travels 3π as 3π, not as π)."""
        d = (x - x0)[self.steerable]
        span = (self.hi - self.lo)[self.steerable]
        short = self.periodic[self.steerable] & (span <= 2 * math.pi + 1e-9)
        d = np.where(short, np.remainder(d + math.pi, 2 * math.pi) - math.pi, d)
        return float(np.linalg.norm(d))

    def _nearer(self, x0: np.ndarray, x: np.ndarray, target: np.ndarray, rng) -> np.ndarray:
        """A serial arm's solution ``x`` from ``x0``, or a nearer one: Newton's method from
        ``x0`` reaches a solution, not always the nearest (a 2R arm started far from both of
        its elbow solutions can take the farther).  Where ``x`` is more than ``NEAR`` away,
        three more starts look for another: ``x0`` mirrored away from ``x`` (2·x0 − x, inside
        the limits) and two random ones."""
        gap = self._distance(x0, x)
        if gap <= NEAR:
            return x
        best = (gap, x)
        starts = [np.clip(2 * x0 - x, self.lo, self.hi)] + [self._random(rng, x0) for _ in range(2)]
        for start in starts:
            y, _, ok = self._solve_planned(start, target)
            gap = self._distance(x0, y) if ok else math.inf
            if gap < best[0] - 1e-9:
                best = (gap, y)
        return best[1]

    def _random_near(self, rng: np.random.Generator, x0: np.ndarray, spread: float) -> np.ndarray:
        """``x0`` with every steerable variable moved by up to ``spread`` of its range."""
        x = x0.copy()
        i = self.steerable
        span = np.where(np.isfinite(self.hi - self.lo), self.hi - self.lo, 2.0)[i]
        x[i] = np.clip(
            x0[i] + rng.uniform(-1.0, 1.0, i.size) * spread * span, self.lo[i], self.hi[i]
        )
        return x

    def _random(self, rng: np.random.Generator, around: np.ndarray | None = None) -> np.ndarray:
        x = rng.uniform(self.lo, self.hi) if around is None else around.copy()
        if around is not None:
            x[self.steerable] = rng.uniform(self.lo, self.hi)[self.steerable]
        return x

    # ---- velocities and singularities
    def split_jacobians(self, x: np.ndarray, angular: bool = True):
        """EE Jacobian columns (actuated, passive) and constraint Jacobian (actuated, passive);
        a passive ball joint's columns are for its angular velocity (``angular_rates``), or
        with ``angular`` False for its angles' rates."""
        poses, jacs = self.evaluate(x[None, :])
        if angular:
            jacs = self.angular_rates(jacs)
        E = jacs[self.ee][0]
        if self.closures:
            G = np.concatenate([c.residual(poses, jacs)[1][0] for c in self.closures])
        else:
            G = np.zeros((0, self.n))
        return E[:, self.actuated], E[:, self.passive], G[:, self.actuated], G[:, self.passive]

    def angular_rates(self, jacs: dict) -> dict:
        """The frames' Jacobians (B, 6, n) with the three columns of each passive ball joint
        (three turns about one point: ``Spherical``, a cable's ends) for its angular velocity
        about the world axes instead of its angles' rates.  The angles are a chart with a
        fold: at pitch ±π/2 the first and last turn share an axis and the columns lose a
        rank the joint does not lose.  Velocities, singular values and the distance to a
        singularity are the mechanism's, not the chart's, in these columns.

        A frame moved by the ball has columns ``[w_k × s; w_k]`` (axes ``w_k``, ``s`` from
        the ball's centre to the frame): ``s`` is fitted to them (two axes are never
        parallel), and the angular velocity's columns are ``[e_j × s; e_j]``."""
        balls = self.balls  # (m, 3)
        if balls.size == 0:
            return jacs
        out = {}
        for k, J in jacs.items():
            moved = np.flatnonzero(np.any(J[:, 3:, balls], axis=(0, 1, 3)))  # balls moving it
            if moved.size == 0:
                out[k] = J
                continue
            J, cols = J.copy(), balls[moved]
            W = np.moveaxis(J[:, 3:, cols], 2, 1)  # (B, m, 3, 3): each ball's axes, as columns
            top = np.moveaxis(J[:, :3, cols], 2, 1)
            # Least squares for s: Σ_k [w_k]×ᵀ[w_k]× = tr(WᵀW)·I − W·Wᵀ, and
            # Σ_k [w_k]×ᵀ·top_k = Σ_k top_k × w_k.
            normal = (W * W).sum((2, 3))[..., None, None] * np.eye(3) - W @ np.swapaxes(W, 2, 3)
            tx, ty, tz = top[:, :, 0], top[:, :, 1], top[:, :, 2]  # (B, m, 3): one per axis k
            wx, wy, wz = W[:, :, 0], W[:, :, 1], W[:, :, 2]
            rhs = np.stack(
                [
                    (ty * wz - tz * wy).sum(2),
                    (tz * wx - tx * wz).sum(2),
                    (tx * wy - ty * wx).sum(2),
                ],
                2,
            )
            s = np.linalg.solve(normal, rhs[..., None])[..., 0]  # (B, m, 3)
            sx, sy, sz = s[..., 0], s[..., 1], s[..., 2]
            zero = np.zeros_like(sx)
            # e_j × s for j = x, y, z, as columns: −[s]×
            skew = np.stack(
                [
                    np.stack([zero, -sz, sy], 2),
                    np.stack([sz, zero, -sx], 2),
                    np.stack([-sy, sx, zero], 2),
                ],
                2,
            )  # (B, m, 3, 3)
            J[:, :3, cols] = -np.moveaxis(skew, 1, 2)
            J[:, 3:, cols] = np.eye(3)[None, :, None, :]
            out[k] = J
        return out

    def actuator_jacobian(self, x: np.ndarray) -> np.ndarray:
        """Actuator rates → EE twist, the passive rates eliminated through the constraints.

        The mechanism's motions are the null space ``N`` of the constraint Jacobian (rates of
        every variable, ``q̇ = N·z``).  The motion is the one whose actuator rates ``N_a·z``
        come nearest those given (least squares: exact where the actuators fix the motion,
        the best fit where more motors than freedoms are given rates that do not fit), and
        of those the least (what the actuators leave free, such as a leg's idle spin or a
        passive tip joint, does not move: as ``forward`` keeps it).

        The task's rows come from the mechanism's motions with ball joints' angular velocity
        (``angular_rates``: right where a ball's angles fold, too); rows outside the task (a
        point robot's turn, which the actuators leave free) as ``forward`` turns it, whose
        steps are least changes of the angles."""
        V = self.velocity_map(*self.split_jacobians(x))
        if self.balls.size and self.task_rows.size < 6:
            free = np.setdiff1d(np.arange(6), self.task_rows)
            V[free] = self.velocity_map(*self.split_jacobians(x, angular=False))[free]
        return V

    def velocity_map(self, Ea, Ep, Ga, Gp) -> np.ndarray:
        """``actuator_jacobian`` from ``split_jacobians``' four blocks."""
        if Gp.shape[0] == 0 or Gp.shape[1] == 0:
            return Ea
        E = np.hstack([Ea, Ep])
        N = _null_space(np.hstack([Ga, Gp]))
        Na = N[: len(self.actuated)]
        return E @ N @ np.linalg.pinv(Na, rcond=1e-10)

    def min_singular_value(self, x: np.ndarray) -> float:
        """Distance to a singularity (0 at one): the smaller of the task Jacobian's least
        singular value (the end effector loses a direction: boundary/inverse singularity)
        and the constraint Jacobian's least non-idle singular value over the passive
        parameters (the locked mechanism gains a motion: direct singularity)."""
        return self.singular_distance(*self.split_jacobians(x))

    def singular_distance(self, Ea, Ep, Ga, Gp) -> float:
        """``min_singular_value`` from ``split_jacobians``' four blocks."""
        J = self.velocity_map(Ea, Ep, Ga, Gp)[np.ix_(self.task_rows, self.task_actuators)]
        s = np.linalg.svd(J, compute_uv=False) if J.size else np.zeros(0)
        # The end effector moves in ``dof`` directions: the dof-th singular value is its
        # distance to a singularity; the rest are 0 by construction (a planar platform's
        # rows out of its plane, the fourth of four cables pulling three freedoms).
        k = s.size if self.dof is None else min(int(self.dof), s.size)
        sigma = float(s[k - 1]) if k > 0 else 0.0
        if Gp.size:
            s = np.linalg.svd(Gp, compute_uv=False)
            k = Gp.shape[1] - self.idle  # singular values that are not idle motions
            if 0 < k <= s.size:
                sigma = min(sigma, float(s[k - 1]))
            elif k > s.size:
                sigma = 0.0
        return sigma
