"""The kinematics of one robot: its variables, frames, closures and solvers (everything
but devices and state).

The model it runs is plain data (``MODEL``, the dict the compiler emits):

* ``variables``: every dynamic parameter (and the extra passive parameters of generic meeting
  vertices): name, role (actuated / sensed / passive / measured), bounds, unit;
* ``frames``: each frame of interest (the end effector, every arrival at a meeting vertex) as
  a product of constant matrices and elementary motions (``frames.py``);
* ``closures``: what two frames must agree on (``pose``, ``position``, ``position+axis``);
* ``plan``: the order in which to solve inverse kinematics block by block;
* ``legs`` / ``points`` / ``cranks`` / ``ur_arm``: the closed form that solves it, if any.

``Kinematics`` is the evaluation and the residuals here, forward kinematics from
``assembly.py``, inverse kinematics from ``inverse.py`` and the velocities from
``singularity.py``."""

from __future__ import annotations

import functools
import math

import numpy as np

# inline: strip-begin
# The solvers register themselves in ``SOLVERS`` when imported (a generated controller
# inlines the ones its robot uses instead).
from . import analytic6r, serial  # noqa: E402, F401
from .assembly import Assembly
from .closed_form import SOLVERS
from .frames import Closure, KinematicFrame, task_residual
from .inverse import InverseKinematics
from .legs import carriage, crank, distance, point, rod  # noqa: E402, F401
from .lm import solve_least_squares
from .se3 import rotvec
from .singularity import Velocities

# inline: strip-end

# The model keys of closed-form legs, in this order.
LEG_KEYS = ("legs", "points", "cranks", "rods", "carriage")


class Kinematics(Assembly, InverseKinematics, Velocities):
    """Frames, closures and solvers of one robot (everything but devices and state)."""

    def __init__(self, model: dict, fast_frames=()):
        self.model = model
        self._variables(model["variables"])
        self.frames = [KinematicFrame(f, self.n) for f in model["frames"]]
        for frame, fast in zip(self.frames, fast_frames):
            frame.fast = fast
        self.closures = [Closure(c) for c in model["closures"]]
        tools = set(model.get("tools", ()))
        self._steering(model, tools)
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
        self._memo = None  # (a configuration's bytes, its pose, its legs' side): ``_here``
        self._closed_forms(model)

    def _variables(self, variables: list) -> None:
        """Names, bounds, periodicity and roles of the model's variables."""
        self.variables = variables
        self.names = [v["name"] for v in variables]
        self.index = {name: i for i, name in enumerate(self.names)}
        self.n = len(variables)
        self.lo = np.array([v["lo"] for v in variables], dtype=float)
        self.hi = np.array([v["hi"] for v in variables], dtype=float)
        self.periodic = np.array(  # a screw's angle never wraps ("periodic": False)
            [
                v.get("periodic", True)
                and v["unit"] == "rad"
                and v["hi"] - v["lo"] >= 2 * math.pi - 1e-9
                for v in variables
            ]
        )
        roles = [v["role"] for v in variables]

        def having(*wanted: str) -> np.ndarray:
            return np.array([i for i, r in enumerate(roles) if r in wanted], dtype=int)

        self.actuated = having("actuated")
        self.solvable = np.array([i for i, r in enumerate(roles) if r != "measured"], dtype=int)
        self.passive = having("passive", "sensed")

    def _steering(self, model: dict, tools: set) -> None:
        """The passive ball joints and the variables inverse kinematics may steer."""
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
        free |= {i for i, name in enumerate(self.names) if name in tools}
        self.steerable = np.array([i for i in self.solvable if int(i) not in free], dtype=int)
        self.steerable_set = {int(i) for i in self.steerable}

    def _closed_forms(self, model: dict) -> None:
        """The closed forms the model names (``closed_form.SOLVERS``, registered by their
        modules): a parallel robot's legs, a UR-type arm; and the fast numeric solver of a
        serial arm (runtime/serial.py) whose end effector only steerable joints move."""
        self.legs = None
        for key in LEG_KEYS:
            if model.get(key):
                self.legs = SOLVERS[key](model[key], self)
                break
        self.ur_arm = SOLVERS["ur_arm"](model["ur_arm"], self) if model.get("ur_arm") else None
        moving = self.frames[self.ee].variables
        chain = not self.closures and self.legs is None and moving
        self.serial = (
            SOLVERS["serial"](self) if chain and self.steerable_set.issuperset(moving) else None
        )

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

    def _distance(self, x0: np.ndarray, x: np.ndarray) -> float:
        """Joint-space distance over the steerable variables: the travel, the short way
        only across the ends of a range of exactly one turn (where both ends are one angle;
        a joint spanning two turns travels 3π as 3π, not as π)."""
        d = (x - x0)[self.steerable]
        span = (self.hi - self.lo)[self.steerable]
        short = self.periodic[self.steerable] & (span <= 2 * math.pi + 1e-9)
        d = np.where(short, np.remainder(d + math.pi, 2 * math.pi) - math.pi, d)
        return float(np.linalg.norm(d))

    def random_near(self, rng: np.random.Generator, x0: np.ndarray, spread: float) -> np.ndarray:
        """``x0`` with every steerable variable moved by up to ``spread`` of its range."""
        x = x0.copy()
        i = self.steerable
        span = np.where(np.isfinite(self.hi - self.lo), self.hi - self.lo, 2.0)[i]
        x[i] = np.clip(
            x0[i] + rng.uniform(-1.0, 1.0, i.size) * spread * span, self.lo[i], self.hi[i]
        )
        return x

    def random_configuration(
        self, rng: np.random.Generator, around: np.ndarray | None = None
    ) -> np.ndarray:
        x = rng.uniform(self.lo, self.hi) if around is None else around.copy()
        if around is not None:
            x[self.steerable] = rng.uniform(self.lo, self.hi)[self.steerable]
        return x
