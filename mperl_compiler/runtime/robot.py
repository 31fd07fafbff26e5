"""The ``Robot`` of a generated controller: state, devices and the contract's API (§4).

``RobotBase`` holds the state (``joint_values``), the devices or the bus, and the lock; the
kinematics are ``kinematics.py``'s, trajectories ``trajectory.py``'s."""

from __future__ import annotations

import decimal
import functools
import math
import numbers
import operator
import threading
from collections.abc import Iterable, Mapping

import numpy as np

from .bus.protocol import (
    FLAG_COMM_LOST,
    FLAG_FAULT,
    FLAG_STOPPED,
    HOME,
    OUT_OF_LIMITS,
    SET_TARGET,
)
from .collision import CollisionGuard, check_motion, check_trajectory, nearest_free
from .devices import VirtualDevice, VirtualFlexSensor
from .errors import (
    ArgumentError,
    AssemblyError,
    BusError,
    LimitError,
    MperlError,
    NodeError,
    NodeRestarted,
    ParameterError,
    StateUnknown,
    Unreachable,
    shown,
)
from .frames import KinematicFrame
from .kinematics import Kinematics
from .statics import MotorLoads
from .task_targets import axis_target, solve_axis_target
from .trajectory import PathFollower, trajectory_arguments


def _locked(method):
    """Run ``method`` holding the robot's lock (see ``RobotBase``: thread safety)."""

    @functools.wraps(method)
    def locked(self, *args, **kwargs):
        with self._lock:
            return method(self, *args, **kwargs)

    return locked


DEFICIENT_RESTARTS = 5  # random restarts for a full pose asked of an arm with < 6 freedoms


class RobotBase:
    """Forward and inverse kinematics, devices and feedback for one robot (see ``MODEL``).

    Thread safety: a ``Robot`` may be shared by threads.  Every public method and property
    holds the robot's lock (one re-entrant lock) for the whole call, so calls run one at a
    time, each sees the state whole (never half a move), and each returns what it computed
    itself: ``move`` and ``actuate`` return the pose they reached, not whatever the state
    is when they return.  A long call (``trajectory``, a move on the bus) makes the others
    wait.

    Faults on the bus: after any ``BusError`` during a move, ``step`` or ``home`` (every
    motor has then been sent STOP) the controller reads every node back and adopts what they
    report; where one does not answer, is unhomed or restarted, the state becomes unknown
    (``StateUnknown`` from moves and from the state) until ``home()`` or ``sync()``.  The
    controller never reports a position the nodes do not have."""

    MODEL: dict = {}
    FRAME_FUNCTIONS: tuple = ()  # generated straight-line code, one per frame
    FEEDBACK_GAIN = 0.8
    MOVE_TIMEOUT = 60.0  # s: a geared hobby stepper homing across its range is slow
    # ``inverse`` and ``move`` check their answer: ``forward`` of it must land within this
    # of the target (metres; plus radians of turn for a 4x4 target).
    VERIFY_TOLERANCE = 1e-6
    # ``trajectory``: at most this many configurations per segment, and in all (a cap, not
    # a stream: the path is checked whole before anything is returned).  About 3 ms each.
    MAX_STEPS = 2000
    MAX_PATH = 10000

    def __init__(self, bus=None, seed: int | None = 0, solver: str = "lm", collisions: bool = True):
        """``bus``: a bus of real nodes (``SerialBus``), None for simulated ones;
        ``seed``: a whole number (or None) for the solvers' random restarts;
        ``solver``: ``"lm"`` (Levenberg–Marquardt, the default) or ``"ccd"`` (cyclic
        coordinate descent on the chain to the end effector, as the MPERL prototype);
        ``collisions``: False turns off the self-collision check of ``move``, ``actuate``
        and ``trajectory`` (``runtime/collision.py``; ``inverse`` gives the kinematic answer)."""
        _check_options(bus, seed, solver, collisions, self.BUS_METHODS)
        self.collisions = collisions
        self._lock = threading.RLock()
        self._unknown: str | None = None  # why the state is unknown (None: it is known)
        # The robot's kinematics and its current configuration (every variable, in
        # ``kinematics.names`` order): public for the compiler's simulation and benchmarks.
        self.kinematics = Kinematics(self.MODEL, self.FRAME_FUNCTIONS)
        self.kinematics.solver = solver
        self._rng = np.random.default_rng(seed)
        kin = self.kinematics
        self.actuators: tuple[str, ...] = tuple(kin.names[i] for i in kin.actuated)
        self.limits: dict[str, tuple[float, float]] = {
            v["name"]: (float(v["lo"]), float(v["hi"]))
            for v in self.MODEL["variables"]
            if ".meet" not in v["name"]
        }
        self.joint_values = np.array(self.MODEL["home"], dtype=float)
        self._target: np.ndarray | None = None
        self._loads = None  # MotorLoads, made on the first motor_loads()
        self._component_frames = None  # KinematicFrames, made on the first frames()
        self._guard: CollisionGuard | None = None  # the collision model, made on first use
        self.devices: dict[str, VirtualDevice] = self._virtual_devices()
        self.nodes: dict[str, dict] = {n["name"]: n for n in self.MODEL.get("nodes", [])}
        self.bus = bus
        if bus is not None:
            self.home()

    def _virtual_devices(self) -> dict[str, VirtualDevice]:
        """A simulated device for each actuated, sensed or measured parameter (at home)."""
        devices: dict[str, VirtualDevice] = {}
        for v in self.MODEL["variables"]:
            if v["role"] == "measured":
                devices[v["name"]] = VirtualFlexSensor(v["name"])
            elif v["role"] in ("actuated", "sensed"):
                devices[v["name"]] = VirtualDevice(v["name"], v["role"], self._value(v["name"]))
        return devices

    # ------------------------------------------------------------------ devices
    BUS_METHODS = (
        "ping",
        "state",
        "home",
        "wait",
        "set_target",
        "read_state",
        "read_sensor",
        "stop_all",
    )
    STEPPERS = ("rotary_stepper", "linear_stepper", "spool")

    @_locked
    def home(self) -> None:
        """(Re)connect to the nodes and go home: ping every node, home the steppers that
        need it (an endstop's), drive every actuator to its home value.  After it the state
        is known again.  (A stepper without an endstop cannot be re-referenced: it takes
        its power-up position for home, so put it there before restarting it.)"""
        if self.bus is None:
            self._unknown = None
            self._drive(np.array(self.MODEL["home"], dtype=float))
            return
        self._unknown = "homing did not finish"
        forget = getattr(self.bus, "forget", None)
        if forget is not None:  # a node that restarted is what homing is for
            forget()
        try:
            self._connect_nodes()
        except BusError:  # (NodeTimeout, NodeError: naming the node) the state stays unknown
            self.bus.stop_all()
            raise
        self.joint_values = np.array(self.MODEL["home"], dtype=float)
        self._unknown = None
        self._target = None
        self._drive(self.joint_values.copy())

    def _connect_nodes(self) -> None:
        """Ping every node and home the steppers that are not homed (waiting for them)."""
        for node in self.nodes.values():
            self.bus.ping(node["address"])
        steppers = [n["address"] for n in self.nodes.values() if n["kind"] in self.STEPPERS]
        for address in steppers:
            if not self.bus.state(address).homed:
                self.bus.home(address)
        if steppers:
            self.bus.wait(steppers, timeout=self.MOVE_TIMEOUT)
        for address in steppers:
            if not self.bus.state(address).homed:
                raise NodeError(
                    f"{self.bus.describe(address)} did not home (no switch found?)",
                    address,
                    self.bus.names.get(address),
                    HOME,
                    -1,
                )

    @_locked
    def sync(self) -> dict[str, float]:
        """Read every node back and adopt what they report (the passive joints solved from
        there); the new configuration.  ``StateUnknown`` where a node does not answer, is
        unhomed, or the readings do not assemble -- then ``home()`` is the way back."""
        if self.bus is None:
            self._unknown = None
            return self.configuration
        try:
            x = self._read_back()
        except MperlError as e:
            self._unknown = str(e)
            raise StateUnknown(f"the robot's state is unknown: {e}") from e
        self._adopt(x)
        self._unknown = None
        return self.configuration

    def _read_back(self) -> np.ndarray:
        """The configuration the nodes report (passive joints solved, nearest the last known
        state); BusError, or MperlError where it is not one the robot can have."""
        x = self.joint_values.copy()
        for name in self.actuators:
            node = self.nodes.get(name)
            if node is None:
                continue  # a virtual device: it holds the value the controller gave it
            state = self.bus.state(node["address"])
            if node["kind"] in self.STEPPERS and not state.homed:
                raise StateUnknown(f"{self.bus.describe(node['address'])} is not homed")
            lo, hi = self.limits[name]
            value = state.position
            if not lo - 1e-5 <= value <= hi + 1e-5:  # the wire's rounding, no more
                raise StateUnknown(
                    f"{self.bus.describe(node['address'])} reports {name} = {value:.6g},"
                    f" outside [{lo:.6g}, {hi:.6g}]"
                )
            x[self.kinematics.index[name]] = min(max(value, lo), hi)
        if self.kinematics.closures:
            solved, err, ok = self.kinematics.follow(self.joint_values, x, self._rng)
            if not ok:
                solved, err, ok = self.kinematics.assemble(x, self._rng)
            if not ok:
                raise StateUnknown(
                    f"the positions the nodes report do not assemble (closure error {err:.3g})"
                )
            x = solved
        return x

    def _adopt(self, x: np.ndarray) -> None:
        for name in self.actuators:
            self.devices[name].set_target(float(x[self.kinematics.index[name]]))
        self.joint_values = x

    def _after_bus_error(self, error: BusError) -> None:
        """Every motor has been stopped: read the nodes back, else mark the state unknown."""
        try:
            self.bus.stop_all()
        except (BusError, OSError):
            pass
        if isinstance(error, NodeRestarted):
            self._unknown = str(error)
            return
        try:
            self._adopt(self._read_back())
        except MperlError as e:
            self._unknown = f"{error}; reading the nodes back: {e}"

    def _check_known(self) -> None:
        if self._unknown is not None:
            raise StateUnknown(
                f"the robot's state is unknown ({self._unknown}); home() or sync() first"
            )

    def _send(self, targets: Mapping[str, float]) -> None:
        """Send every actuator on the bus its target and wait until all have arrived there
        (each within a motor step, none stopped by a fault or its link watchdog)."""
        sent: dict[int, tuple[str, float]] = {}
        try:
            for name, value in targets.items():
                node = self.nodes.get(name)
                if node is not None:
                    self.bus.set_target(node["address"], value)
                    sent[node["address"]] = (name, value)
            if sent:
                states = self.bus.wait(list(sent), timeout=self.MOVE_TIMEOUT)
                for address, (name, value) in sent.items():
                    self._check_arrival(address, name, value, states[address])
        except NodeError as e:
            if e.status == OUT_OF_LIMITS:
                self.bus.stop_all()  # nothing moved that the state does not know of
                self._after_bus_error(e)
                raise LimitError(
                    f"the node of {e.name or e.address} refused its target: {e}"
                ) from e
            self._after_bus_error(e)
            raise
        except BusError as e:
            self._after_bus_error(e)
            raise

    def _check_arrival(self, address: int, name: str, value: float, state) -> None:
        """NodeError unless the node stands at ``value`` (a step) and was not stopped."""
        spu = float(self.nodes[name].get("steps_per_unit") or 1e6)
        tol = 1.0 / spu + 2e-6  # a step of the motor, and the wire's micro-units
        stopped = state.flags & (FLAG_STOPPED | FLAG_COMM_LOST | FLAG_FAULT)
        if stopped or abs(state.position - value) > tol:
            why = "was stopped" if stopped else "did not get there"
            raise NodeError(
                f"{self.bus.describe(address)} {why}: at {state.position:.6g},"
                f" its target {value:.6g}; STOP was sent to every node",
                address,
                self.bus.names.get(address),
                SET_TARGET,
                -1,
            )

    def _read(self, name: str) -> float:
        """A sensed or measured parameter: from its node on the bus, or its virtual device."""
        node = self.nodes.get(name) if self.bus is not None else None
        if node is None:
            return self.devices[name].read()
        if node["kind"] == "load_cell":
            # READ_STATE first: a load cell that restarted has zeroed itself at today's
            # load, and only READ_STATE's boot count tells (NodeRestarted).
            self.bus.state(node["address"])
            return self.bus.read_sensor(node["address"]).value
        return self.bus.read_state(node["address"])

    # ------------------------------------------------------------------ state
    def _value(self, name: str) -> float:
        return float(self.joint_values[self.kinematics.index[name]])

    @property
    @_locked
    def state(self) -> dict[str, float]:
        """Every joint variable of the current configuration (actuated and passive)."""
        self._check_known()
        return {n: float(v) for n, v in zip(self.kinematics.names, self.joint_values)}

    @property
    @_locked
    def configuration(self) -> dict[str, float]:
        """The actuator values of the current configuration."""
        self._check_known()
        return {n: self._value(n) for n in self.actuators}

    @property
    @_locked
    def pose(self) -> np.ndarray:
        """The end effector's current pose (4x4, world frame)."""
        self._check_known()
        return self.kinematics.pose(self.joint_values)

    # ------------------------------------------------------------------ checks
    def _with_actuators(self, values: Mapping[str, float]) -> np.ndarray:
        if not isinstance(values, Mapping):
            raise ArgumentError(
                "actuator values are a mapping of actuator names to numbers, such as"
                f" {{{self.actuators[0]!r}: 0.0}}, not a {type(values).__name__}"
            )
        x = self.joint_values.copy()
        for name, value in values.items():
            if name not in self.kinematics.index or name not in self.actuators:
                close = [a for a in self.actuators if a.lower() == str(name).lower()]
                hint = f"; did you mean '{close[0]}'?" if close else ""
                raise ParameterError(
                    f"'{name}' is not an actuator of this robot{hint}"
                    f" (actuators: {', '.join(self.actuators)})"
                )
            value = _number(value, f"the value of {name}")
            lo, hi = self.limits[name]
            if not (lo - 1e-12 <= value <= hi + 1e-12) or not math.isfinite(value):
                raise LimitError(f"{name} = {value:.6g} is outside its limits [{lo:.6g}, {hi:.6g}]")
            x[self.kinematics.index[name]] = value
        return x

    @staticmethod
    def _target_array(target) -> np.ndarray:
        """A point ``(x, y, z)`` or a 4x4 pose, checked (finite; a proper rotation), in plain
        Python: this runs before every solve, and numpy's checks cost more than a solve."""
        t = _numbers(target, "a target is a point (x, y, z) or a 4x4 pose")
        if t.shape not in ((3,), (4, 4)):
            raise ArgumentError(
                f"a target is a point (x, y, z) or a 4x4 pose, not an array of shape {t.shape}"
            )
        rows = t.tolist()
        flat = rows if t.shape == (3,) else [v for row in rows for v in row]
        if not math.isfinite(sum(flat)):
            raise ArgumentError("a target must be finite")
        if t.shape == (4, 4):
            (a, b, c, _), (d, e, f, _), (g, h, i, _), last = rows
            gram = (
                a * a + b * b + c * c - 1,
                d * d + e * e + f * f - 1,
                g * g + h * h + i * i - 1,
                a * d + b * e + c * f,
                a * g + b * h + c * i,
                d * g + e * h + f * i,
            )
            det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
            if max(map(abs, gram)) > 1e-6 or det < 0:
                raise ArgumentError("the rotation part of a 4x4 target must be a rotation matrix")
            if last != [0.0, 0.0, 0.0, 1.0]:
                raise ArgumentError("the last row of a 4x4 target must be (0, 0, 0, 1)")
        return t

    @staticmethod
    def _targets_array(targets) -> np.ndarray:
        """``_target_array`` for many targets at once: (B, 3) points or (B, 4, 4) poses."""
        what = "targets are a sequence of points (x, y, z) or of 4x4 poses, all alike"
        t = _numbers(targets, what)
        if t.ndim < 2 or t.shape[1:] not in ((3,), (4, 4)):
            raise ArgumentError(f"{what}, not an array of shape {t.shape}")
        if not np.all(np.isfinite(t)):
            raise ArgumentError("a target must be finite")
        if t.shape[1:] == (4, 4):
            R = t[:, :3, :3]
            gram = np.swapaxes(R, 1, 2) @ R - np.eye(3)
            if np.any(np.abs(gram) > 1e-6) or np.any(np.linalg.det(R) < 0):
                raise ArgumentError("the rotation part of a 4x4 target must be a rotation matrix")
            if np.any(t[:, 3] != (0.0, 0.0, 0.0, 1.0)):
                raise ArgumentError("the last row of a 4x4 target must be (0, 0, 0, 1)")
        return t

    # ------------------------------------------------------------------ kinematics
    def _assemble(self, values: Mapping[str, float], pose_only: bool = False) -> np.ndarray:
        """The configuration the motors reach with ``values`` (or, ``pose_only``, just the
        end-effector pose); AssemblyError if the mechanism cannot take them."""
        target = self._with_actuators(values)
        if pose_only:
            x, err, ok = self.kinematics.forward_pose(self.joint_values, target, self._rng)
        else:
            x, err, ok = self.kinematics.follow(self.joint_values, target, self._rng)
        if not ok:
            if math.isinf(err):  # the following stopped short: is there no path, or no fit?
                _, err, exists = self.kinematics.assemble(target, self._rng, restarts=10)
                if exists:
                    raise AssemblyError(
                        "the motors cannot take the mechanism to these actuator values from"
                        " its current configuration: moving them straight there, the passive"
                        " joints cannot follow (a singularity on the way); moving in steps"
                        " along another path (trajectory) may get there",
                        math.inf,
                    )
            raise AssemblyError(
                f"the mechanism cannot be assembled with these actuator values"
                f" (closure error {err:.3g})",
                err,
            )
        return x

    def _solve(self, target, start: np.ndarray | None = None) -> np.ndarray:
        t = self._target_array(target)
        # An arm of fewer than 6 freedoms takes only a thin set of full poses: searching 30
        # random restarts for one it cannot take cost seconds; a few settle it.
        deficient = t.shape == (4, 4) and self.MODEL.get("dof", 6) < 6
        restarts = {"restarts": DEFICIENT_RESTARTS} if deficient else {}
        start = self.joint_values if start is None else start
        x, err, ok = self.kinematics.solve_target(start, t, self._rng, **restarts)
        if ok:
            return x
        if deficient and err > 0.0 and not self.MODEL.get("underactuated"):
            raise self._too_few_freedoms(err)
        raise self._unreachable(t, x, err, start)

    def _too_few_freedoms(self, err: float) -> Unreachable:
        """The ``Unreachable`` of a full pose missed by an arm of fewer than 6 freedoms."""
        dof = self.MODEL["dof"]
        return Unreachable(
            f"the pose cannot be reached (closest miss {err:.3g}, metres off plus radians"
            f" turned): the robot has {dof} degree{'s' if dof != 1 else ''} of freedom and a"
            f" full pose asks for 6, so it takes only the poses of a {dof}-dimensional set;"
            " give a point (x, y, z), or a pose it can take (forward of a configuration)",
            err,
        )

    def _unreachable(self, t: np.ndarray, x: np.ndarray, err: float, start: np.ndarray):
        """The ``Unreachable`` that explains why the solver's best ``x`` (``err`` off) from
        ``start`` does not reach ``t``."""
        what = "pose" if t.shape == (4, 4) else f"point ({t[0]:.4g}, {t[1]:.4g}, {t[2]:.4g})"
        legs = self.kinematics.legs
        if legs is not None and t.shape == (3,) and legs.beyond(t) > 0.0:
            return Unreachable(
                f"the {what} is out of the legs' reach: at least {err:.3g} m from where"
                " their lengths allow the end effector to be, whatever its orientation",
                err,
            )
        # ``miss``: metres from the point, plus radians of turn for a pose -- where the
        # nearest configuration found meets the closures (else it is their residual)
        unit = " m" if t.shape == (3,) else " (metres off plus radians turned)"
        if self.kinematics.closures and self.kinematics.closure_error(x) > 1e-6:
            unit = ", a closure residual: nothing near it assembles"
        if self.MODEL.get("underactuated"):
            miss = "" if err == 0.0 else f" (closest miss {err:.3g}{unit})"
            return Unreachable(
                f"the {what} cannot be reached by the motors alone{miss}: the mechanism is"
                " underactuated (compiled with --allow-underactuated), so its free joints"
                " go where the motors' moves and the loads push them, not to a target",
                err,
            )
        if err == 0.0:
            return self._not_reached_from(start, t, what)
        return Unreachable(
            f"the {what} cannot be reached within the joint limits (closest miss {err:.3g}{unit})",
            err,
        )

    def _not_reached_from(self, start: np.ndarray, t: np.ndarray, what: str) -> Unreachable:
        """The ``Unreachable`` of a target some configuration reaches (the solver's miss is
        0) but the motors cannot move to from ``start``."""
        if self.kinematics.lies_across(start, t):
            return Unreachable(
                f"the {what} lies across a singularity from the current configuration (the"
                " legs' Jacobian changes sign between them): no motion of the motors takes"
                " the mechanism there without passing one",
                0.0,
            )
        return Unreachable(
            f"the {what} is not reached by moving the motors straight from the current"
            " configuration: on the way the mechanism meets a singularity or ends in"
            " another assembly mode; a trajectory of small steps may reach it, if it is"
            " in this assembly mode",
            0.0,
        )

    @_locked
    def forward(self, values: Mapping[str, float]) -> np.ndarray:
        """End-effector pose (4x4) for these actuator values; the state does not change."""
        return self._assemble(values, pose_only=True)

    @_locked
    def inverse(self, target) -> dict[str, float]:
        """Actuator values reaching ``target`` (a point, or a 4x4 pose), nearest the current
        configuration and inside every limit; the state does not change.

        A parallel robot's closed-form legs give the target's own values, in the working
        mode nearest the current one (a target across the legs' singularities from here is
        refused).  Every answer is checked before it is returned: ``forward`` of it -- the
        motors moved straight there from the current state -- lands within
        ``VERIFY_TOLERANCE`` of the target; else the full solver is tried, and if its answer
        does not either, ``Unreachable`` (a trajectory may reach what the straight move
        does not).  The check costs a ``forward`` (about 0.4 ms on the five-bar).

        A serial arm also takes a point and a tool axis, ``((x, y, z), (ax, ay, az))``: the
        end effector's origin there, its z axis along the direction (``runtime/task_targets``)."""
        axis = axis_target(target)
        if axis is not None:
            return self._actuator_values(
                solve_axis_target(self.kinematics, self.joint_values, *axis, self._rng)
            )
        t = self._target_array(target)
        # The kinematic answer only: ``move`` is where a colliding answer is traded for the
        # nearest collision-free one (searching here made every call on an arm whose
        # printed parts touch over most of its workspace 7x slower, for nothing moved).
        x = self.kinematics.solve_actuators(self.joint_values, t)
        if x is not None:
            values = self._actuator_values(x)
            if self._miss(values, t) <= self.VERIFY_TOLERANCE:
                return values
        x = self._solve(t)  # every variable (and, where unreachable, the reason)
        values = self._actuator_values(x)
        miss = self._miss(values, t)
        if miss > self.VERIFY_TOLERANCE:
            raise Unreachable(
                f"the {_what(t)} is not reached: the best solution found, given to forward,"
                f" lands {_how_far(miss, t)} from it (more than {self.VERIFY_TOLERANCE:g})",
                miss,
            )
        return values

    def _actuator_values(self, x: np.ndarray) -> dict[str, float]:
        """The actuators' values in configuration ``x``, by name."""
        return {n: float(x[self.kinematics.index[n]]) for n in self.actuators}

    def _collision_guard(self) -> CollisionGuard | None:
        """The collision model, or None where it is off or the robot has none."""
        if not self.collisions or "collision" not in self.MODEL:
            return None
        if self._guard is None:
            data = self.MODEL["component_frames"]
            self._guard = CollisionGuard(self.MODEL["collision"], data, self.kinematics.n)
        return self._guard

    def _free(self, x: np.ndarray, t: np.ndarray, accept) -> np.ndarray:
        """``x``, or the nearest collision-free solution of ``t``; ``CollisionError`` where
        none is found (``move``)."""
        guard = self._collision_guard()
        return x if guard is None else nearest_free(self, guard, x, t, accept)

    def _miss(self, values: Mapping[str, float], t: np.ndarray) -> float:
        """How far ``forward(values)`` lands from target ``t`` (inf: it does not assemble)."""
        try:
            if self.kinematics.closures:
                pose = self._assemble(values, pose_only=True)
            else:  # a serial robot's forward is its pose there (no joint to follow)
                pose = self.kinematics.pose(self._with_actuators(values))
        except MperlError:
            return math.inf
        return _task_miss(pose, t)

    @_locked
    def inverse_many(self, targets) -> tuple[np.ndarray, np.ndarray]:
        """``inverse`` of every one of ``targets`` (points, or 4x4 poses), each from the
        current configuration, as separate calls would give, but solved together where the
        robot has closed-form legs.  Returns the actuator values (B x len(actuators), in the
        order of ``actuators``; NaN where unreachable) and a mask of the reached targets.
        The state does not change.  (Unlike ``inverse``, these answers are not checked one
        by one with ``forward``.)"""
        t = self._targets_array(targets)
        X, ok = self.kinematics.solve_targets(
            self.joint_values, t, self._rng, actuators_only=True, follow=False
        )
        values = X[:, self.kinematics.actuated]
        values[~ok] = np.nan
        return values, ok

    @_locked
    def actuate(self, values: Mapping[str, float]) -> np.ndarray:
        """Drive the actuators to ``values``; returns the reached pose."""
        self._check_known()
        x = self._assemble(values)
        guard = self._collision_guard()
        if guard is not None:
            guard.check(x, "at these actuator values")
            check_motion(self, guard, x)  # and on the way there
        self._drive(x)
        pose = self.kinematics.pose(x)
        self._target = self._task_target(pose)  # what ``step`` now holds
        return pose

    @_locked
    def move(self, target) -> np.ndarray:
        """Move the end effector to ``target`` (inverse + actuate); returns the reached pose
        (checked: within ``VERIFY_TOLERANCE`` of the target, before anything moves)."""
        self._check_known()
        t = self._target_array(target)
        x = self._solve(t)
        x = self._free(
            x, t, lambda y: _task_miss(self.kinematics.pose(y), t) <= self.VERIFY_TOLERANCE
        )
        pose = self.kinematics.pose(x)
        miss = _task_miss(pose, t)
        if miss > self.VERIFY_TOLERANCE:  # (the closures: the solver's own test, ``ok``)
            raise Unreachable(
                f"the {_what(t)} is not reached: the solution found lands {_how_far(miss, t)}"
                f" from it (more than {self.VERIFY_TOLERANCE:g}); nothing was moved",
                miss,
            )
        guard = self._collision_guard()
        if guard is not None:  # the target is free (``_free``): now the way there
            check_motion(self, guard, x)
        self._drive(x)
        self._target = t
        return pose

    def _task_target(self, T: np.ndarray) -> np.ndarray:
        """Pose ``T`` as a target of this robot's task (a copy): its position where that is
        the task."""
        return T[:3, 3].copy() if self.kinematics.task_rows.size == 3 else T.copy()

    def _drive(self, x: np.ndarray) -> None:
        """Send every actuator its target, then adopt the configuration (all or nothing)."""
        targets = self._actuator_values(x)
        if self.bus is not None:
            self._send(targets)
        for name, value in targets.items():
            self.devices[name].set_target(value)
        for name, device in self.devices.items():
            if device.role == "sensed":  # the simulated encoder turns with its joint
                device.value = float(x[self.kinematics.index[name]])
        self.joint_values = x

    def _configuration(self, values: Mapping[str, float] | None) -> np.ndarray:
        if values is None:
            self._check_known()
            return self.joint_values
        return self._assemble(values)

    @_locked
    def jacobian(self, values: Mapping[str, float] | None = None) -> np.ndarray:
        """6 x len(actuators): actuator rates to the end effector's twist (vx vy vz wx wy wz
        of its origin, world frame); passive rates follow from the closures."""
        return self.kinematics.actuator_jacobian(self._configuration(values))

    @_locked
    def min_singular_value(self, values: Mapping[str, float] | None = None) -> float:
        """Distance to a singularity: 0 at any singularity, serial or parallel."""
        return self.kinematics.min_singular_value(self._configuration(values))

    @_locked
    def motor_loads(
        self, q: Mapping[str, float] | None = None, payload: float = 0.0
    ) -> dict[str, dict]:
        """The static torque (N·m) or force (N) each motor must deliver to hold the printed
        robot against gravity at actuator values ``q`` (the current configuration by
        default; passive joints solved as ``forward`` does) with ``payload`` kg at the end
        effector: ``{actuator: {"load", "rated", "unit", "share"}}``, ``rated`` the drive's
        holding value and ``share`` the load's share of it (above 1: it cannot hold)."""
        if not (isinstance(payload, (int, float)) and math.isfinite(payload) and payload >= 0):
            raise ArgumentError(f"payload is a mass in kg, 0 or more, not {payload!r}")
        if "loads" not in self.MODEL:
            raise ArgumentError("this controller was compiled without the parts' masses")
        if self._loads is None:
            self._loads = MotorLoads(self.kinematics, self.MODEL["loads"])
        return self._loads.report(self._configuration(q), float(payload))

    @_locked
    def frames(self, q: Mapping[str, float] | None = None) -> dict[str, np.ndarray]:
        """``{frame name: 4x4 world pose}`` of every component's frames at actuator values
        ``q`` (the current configuration by default; passive joints solved as ``forward``
        does): ``C`` its input frame, ``C:out`` its output frame, and ``C:<param>`` where a
        piece turns with some of its joints (a Universal's cross: ``C:yaw``). The printed
        parts of ``<module>.json``'s ``"parts"`` are placed in these frames."""
        x = self._configuration(q)
        frames = self._component_frames
        if frames is None:  # built on first use: most scripts never ask
            frames = [KinematicFrame(f, self.kinematics.n) for f in self.MODEL["component_frames"]]
            self._component_frames = frames
        return component_poses(frames, self.MODEL["component_frames"], x)

    # ------------------------------------------------------------------ motion
    @_locked
    def trajectory(self, waypoints: Iterable, steps: int = 50) -> list[dict[str, float]]:
        """Actuator values along straight lines between the waypoints (points, or 4x4 poses
        whose rotation follows the geodesic): ``steps`` configurations per segment, both ends
        included.  The state does not change: nothing is moved.

        Each configuration is solved from the one before, so the path stays on one branch of
        the inverse kinematics; a step whose actuator change is out of proportion to its
        length (a jump to another branch) is bisected until it is not, and refused with
        ``SingularityError`` if it stays a jump.  ``SingularityError`` also where the
        distance to a singularity (``min_singular_value``) drops below the compiled
        threshold: where the stored singularity map has a near-singular point close to the
        line, the step is checked at finer sub-steps; the live value decides.
        ``Unreachable`` where the line leaves the workspace.

        Periodic joints are reported wrapped into their range, as ``inverse`` reports them.

        A cap, not a stream: at most ``MAX_STEPS`` per segment and ``MAX_PATH``
        configurations in all (``ArgumentError`` beyond), since the whole path is checked
        before any of it is returned.
        """
        points, steps = trajectory_arguments(
            waypoints, steps, self.MAX_STEPS, self.MAX_PATH, self._target_array
        )
        self._check_known()
        follower = PathFollower(self)
        path = follower.follow(points, steps)
        guard = self._collision_guard()
        if guard is not None:
            check_trajectory(self, guard, np.array(follower.configurations))  # and between
        return path

    @_locked
    def step(self) -> float:
        """One feedback cycle: read every node (actuator positions, encoders, a FlexBeam's
        bend), update the model, re-solve the inverse kinematics for the target with what was
        read, and move the actuators part of the way there (a proportional controller: the
        gain below one keeps closed chains stable).  The target is the last ``move``'s, or the
        pose the last ``actuate`` reached (its position, for a robot whose task is a point).

        Returns the end effector's distance from its target before the correction."""
        self._check_known()
        x = self.joint_values.copy()
        try:
            for name in self.devices:
                x[self.kinematics.index[name]] = self._read(name)
        except BusError as e:
            self._after_bus_error(e)
            raise
        if self._target is None:  # hold where the robot is
            self._target = self._task_target(self.kinematics.pose(self.joint_values))
        target = self._target
        pose = self.kinematics.pose(x)
        if target.shape == (3,):
            residual = float(np.linalg.norm(pose[:3, 3] - target))
        else:
            residual = float(np.linalg.norm(pose[:3, 3] - target[:3, 3]))
        solved = self._solve(target, start=x)
        corrected = x.copy()
        for i in self.kinematics.actuated:
            corrected[i] = x[i] + self.FEEDBACK_GAIN * (solved[i] - x[i])
        corrected, err, ok = self.kinematics.follow(x, corrected, self._rng)
        if not ok:
            raise AssemblyError("the feedback correction cannot be assembled", err)
        self._drive(corrected)
        return residual


def _check_options(bus, seed, solver, collisions, bus_methods: tuple[str, ...]) -> None:
    """``ArgumentError`` unless ``Robot``'s arguments are of the kinds it takes."""
    if not isinstance(collisions, bool):
        raise ArgumentError(f"collisions is True or False, not {shown(collisions)}")
    if not isinstance(solver, str) or solver not in ("lm", "ccd"):
        raise ArgumentError(f"solver is 'lm' or 'ccd', not {shown(solver)}")
    _check_seed(seed)
    missing = [m for m in bus_methods if not hasattr(bus, m)] if bus is not None else []
    if missing:
        raise ArgumentError(
            f"bus is a SerialBus, a VirtualBus or a MixedBus (a {type(bus).__name__} has"
            f" no {', '.join(missing)}), or None for simulated devices"
        )


def _check_seed(seed) -> None:
    """``ArgumentError`` unless ``seed`` is None or a whole number >= 0 (not a bool)."""
    try:
        if seed is not None and (isinstance(seed, bool) or operator.index(seed) < 0):
            raise TypeError
    except TypeError:
        raise ArgumentError(
            f"seed is a whole number, at least 0 (or None), not {shown(seed)}"
        ) from None


def component_poses(frames: list, data: list[dict], x: np.ndarray) -> dict[str, np.ndarray]:
    """World poses of the component frames (``KinematicFrame``s of ``data``, each relative to
    its ``"parent"``, parents first) at configuration ``x``."""
    X = x[None, :]
    poses: list[np.ndarray] = []
    for frame, d in zip(frames, data):
        T = frame.evaluate(X, jacobian=False)[0][0]
        poses.append(T if d["parent"] < 0 else poses[d["parent"]] @ T)
    return {f.name: T for f, T in zip(frames, poses)}


def _numbers(value, what: str) -> np.ndarray:
    """``value`` as an array of floats; ``ArgumentError`` saying ``what`` it should be where
    it is not numbers (text, ragged nesting, other objects).  Real numbers of any type
    (``Fraction``, ``Decimal``, numpy scalars) are numbers."""
    try:
        raw = np.asarray(value)
        if raw.dtype.kind in "biuf":
            return raw.astype(float)
        if raw.dtype.kind != "O" or any(v is None or isinstance(v, (str, bytes)) for v in raw.flat):
            raise TypeError
        return raw.astype(float)
    except (TypeError, ValueError, ArithmeticError):
        raise ArgumentError(f"{what}, not {shown(value)}") from None


def _number(value, what: str) -> float:
    """``value`` as a float: any real number, a numpy scalar or 0-d array of one
    (``ArgumentError`` for anything else, text included)."""
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "biuf":
        return float(value)
    if isinstance(value, (numbers.Real, decimal.Decimal)):
        try:
            return float(value)
        except OverflowError:  # 10**400, Fraction(10**400, 3): beyond every limit
            return math.inf if value > 0 else -math.inf
        except (ValueError, ArithmeticError):  # Decimal('sNaN')
            pass
    raise ArgumentError(f"{what} is a number, not {shown(value)}")


def _task_miss(pose: np.ndarray, t: np.ndarray) -> float:
    """Metres from ``pose`` to target ``t`` (a point); plus radians of turn (a 4x4 pose)."""
    p = pose[:3, 3].tolist()
    q = (t if t.shape == (3,) else t[:3, 3]).tolist()
    miss = math.dist(p, q)
    if t.shape == (4, 4):
        # The angle of the turn between them, as atan2(sin, cos): exact near zero too.
        (a, b, c), (d, e, f), (g, h, i) = (t[:3, :3] @ pose[:3, :3].T).tolist()
        miss += math.atan2(0.5 * math.hypot(h - f, c - g, d - b), 0.5 * (a + e + i - 1))
    return miss if math.isfinite(miss) else math.inf


def _what(t: np.ndarray) -> str:
    return "pose" if t.shape == (4, 4) else f"point ({t[0]:.4g}, {t[1]:.4g}, {t[2]:.4g})"


def _how_far(miss: float, t: np.ndarray) -> str:
    if math.isinf(miss):
        return "nowhere (it does not assemble)"
    return f"{miss:.3g} m" if t.shape == (3,) else f"{miss:.3g} (metres off plus radians turned)"


def save_trajectory(path, configurations: Iterable[Mapping[str, float]]) -> None:
    """Write configurations (what ``robot.trajectory(...)`` returns: a list of ``{actuator:
    value}``) to the file ``path`` as JSON, the form the trajectory player of the robot's
    3-D page (``<module>.html``) loads."""
    import json  # (here: nothing else in the controller writes files)

    if isinstance(configurations, (str, bytes, Mapping)) or not isinstance(
        configurations, Iterable
    ):
        raise ArgumentError(f"configurations are a list of dicts, not {shown(configurations)}")
    rows = []
    for c in configurations:
        if not isinstance(c, Mapping):
            raise ArgumentError(f"a configuration is a dict of actuator values, not {shown(c)}")
        row = {str(k): _number(v, f"the value of {k}") for k, v in c.items()}
        if not all(math.isfinite(v) for v in row.values()):
            raise ArgumentError("a configuration's values must be finite")
        rows.append(row)
    with open(path, "w", encoding="utf-8") as f:
        json.dump(rows, f, indent=1)
        f.write("\n")
