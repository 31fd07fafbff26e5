"""Self-collision (issue 17, items 3 and 4): the controller's boxes hold every printed body,
their verdicts are conservative against the exact meshes on random poses, the map carries
the verdicts, and the controller refuses a pose or a path on which two parts touch."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from manifold3d import Manifold, OpType

from mperl_compiler import pipeline
from mperl_compiler.analysis import collision
from mperl_compiler.backends import mesh_bridge
from mperl_compiler.backends.parts import dimensions as dim
from mperl_compiler.frontend import load
from mperl_compiler.runtime.collision import (
    CollisionError,
    CollisionGuard,
    CollisionModel,
    _overlap,
)

from .backends.test_parts import OWN
from .builds import controller, report
from .robots import ROOT


@cache
def _prepared(name: str, mapped: bool = True):
    text = OWN.get(name) or (ROOT / "examples" / f"{name}.mperl").read_text()
    program = load(f"{name}.mperl", text)
    options = dict(program.options)
    a = pipeline.analyse(program, options)
    if mapped:
        a = pipeline.with_workspace(a)
    bodies = mesh_bridge.emit(a, options).bodies
    a = collision.with_collisions(a, bodies, options)
    mm = 1000.0 * float(options.get("scale") or dim.DEFAULT_SCALE)
    return a, bodies, a.controller.collision, mm


def _box_solid(centre, axes, half) -> Manifold:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = axes, centre
    return Manifold.cube(tuple(2 * half), center=True).transform(T[:3, :])


@pytest.mark.parametrize("name", ["dual_scara", "arm6"])
def test_the_boxes_hold_every_body(name):
    """Each body minus the union of its boxes leaves nothing (manifold3d's difference)."""
    _, bodies, _, _ = _prepared(name)
    for body in bodies:
        boxes = [_box_solid(*b) for b in collision.cover(body.solid)]
        assert boxes, body.part
        left = Manifold.batch_boolean([body.solid, *boxes], OpType.Subtract)
        assert left.volume() < 1e-6 * max(body.solid.volume(), 1.0), body.part


def test_the_separating_axis_test_against_sampled_points():
    """Random box pairs: where a sampled point lies in both, the test says they overlap;
    where the boxes' vertices are far apart, that they do not (independent geometry)."""
    rng = np.random.default_rng(3)
    for _ in range(300):
        boxes = []
        for _ in range(2):
            q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
            boxes.append((rng.uniform(-1, 1, 3), q, rng.uniform(0.1, 0.8, 3)))
        (ca, Aa, ha), (cb, Ab, hb) = boxes
        said = bool(_overlap((ca[None], Aa[None]), (cb[None], Ab[None]), ha[None], hb[None])[0])
        points = rng.uniform(-2, 2, size=(4000, 3))
        inside_a = np.all(np.abs((points - ca) @ Aa) <= ha, axis=1)
        inside_b = np.all(np.abs((points - cb) @ Ab) <= hb, axis=1)
        if np.any(inside_a & inside_b):
            assert said
        if np.linalg.norm(ca - cb) > np.linalg.norm(ha) + np.linalg.norm(hb):
            assert not said


@pytest.mark.parametrize("name", ["dual_scara", "arm6", "scara_slide"])
def test_conservative_against_exact_meshes_on_2000_poses(name):
    """The boxes never call a pose free where the exact meshes touch."""
    a, bodies, data, mm = _prepared(name)
    X = collision.random_configurations(a, 2000, np.random.default_rng(7))
    assert len(X) == 2000
    result = collision.audit(a, bodies, data, X, mm)
    assert result.missed == 0
    assert result.flagged >= result.colliding


def test_pairs_joined_by_a_joint_are_not_checked():
    """The five-bar's beams meeting at an elbow, a beam and its motor: never a pair."""
    _, _, data, _ = _prepared("dual_scara")
    pairs = {frozenset((data["parts"][i], data["parts"][j])) for i, j in data["pairs"]}
    assert frozenset(("B0", "B1")) not in pairs
    assert frozenset(("R0", "B0")) not in pairs
    assert frozenset(("B0", "Arm2.B0")) in pairs  # the two proximal beams can meet


def test_the_map_says_where_parts_collide():
    """The JSON's map: a verdict per point (None where unreached), the pair where not
    free, the free share; the colliding points of the five-bar are real (exact meshes)."""
    smap = report("dual_scara")["singularity_map"]
    free, pairs = smap["collision_free"], smap["collision"]
    assert len(free) == len(smap["points"]) == len(pairs)
    for f, msv, pair in zip(free, smap["msv"], pairs):
        assert (f is None) == (msv is None)
        assert (pair is not None) == (f is False)
    reached = [f for f in free if f is not None]
    assert smap["collision_free_share"] == pytest.approx(sum(reached) / len(reached))
    a, bodies, data, mm = _prepared("dual_scara")
    exact = collision.ExactMeshes(list(bodies), mm)
    ours = a.singularity_map
    for i, f in enumerate(ours["collision_free"]):
        if f is False:
            frames = {k: v[0] for k, v in collision.frames_at(a, a.map_configurations[i]).items()}
            assert exact.contacts(frames, [tuple(ours["collision"][i])])


def test_the_controller_refuses_a_pose_where_parts_touch():
    """``actuate`` at a configuration where the map found two parts touching raises
    ``CollisionError`` naming both; ``Robot(collisions=False)`` lets it through."""
    a, _, _, _ = _prepared("dual_scara")
    bad = [i for i, f in enumerate(a.singularity_map["collision_free"]) if f is False]
    assert bad
    mod = controller("dual_scara")
    kin = a.kinematics()
    x = a.map_configurations[bad[0]]
    values = {n: float(x[kin.index[n]]) for n in mod.Robot().actuators}
    robot = mod.Robot()
    with pytest.raises(mod.CollisionError) as err:
        robot.actuate(values)
    assert set(err.value.parts) <= set(a.controller.collision["parts"])
    assert all(f"'{p}'" in str(err.value) for p in err.value.parts)
    assert np.allclose(robot.joint_values, np.asarray(a.home))  # nothing moved
    mod.Robot(collisions=False).actuate(values)
    with pytest.raises(mod.ArgumentError):
        mod.Robot(collisions="no")


def test_a_path_through_a_collision_says_where():
    """A trajectory from a free map point to a colliding neighbour (from home the straight
    paths leave the five-bar's workspace) stops with the step and the place."""
    a, _, _, _ = _prepared("dual_scara")
    smap = a.singularity_map
    mod = controller("dual_scara")
    kin = a.kinematics()
    points = np.array([p if p is not None else [np.nan] * 3 for p in smap["points"]], float)
    free = [j for j, f in enumerate(smap["collision_free"]) if f]
    for i, f in enumerate(smap["collision_free"]):
        if f is not False:
            continue
        j = min(free, key=lambda j: float(np.linalg.norm(points[j] - points[i])))
        robot = mod.Robot()
        x = a.map_configurations[j]
        robot.collisions = False
        robot.actuate({n: float(x[kin.index[n]]) for n in robot.actuators})
        robot.collisions = True
        try:
            robot.trajectory([robot.pose[:3, 3], points[i]], steps=20)
        except mod.CollisionError as e:
            assert "step" in e.where and "near (" in e.where
            return
        except mod.MperlError:
            continue
    pytest.fail("no trajectory to a colliding map point was refused")


def test_the_build_warns_where_home_collides():
    """The Stewart platform's legs still interpenetrate at home: the collision check says
    the home pose collides, naming two parts no joint joins."""
    a, _, _, _ = _prepared("gough_stewart", mapped=False)
    said = [w for w in a.warnings if "the home pose collides" in w.message]
    assert len(said) == 1 and "parts '" in said[0].message


def test_the_model_flags_what_it_is_built_from():
    """A model of two unit boxes: apart, touching across a gap smaller than nothing, and
    turned into each other."""
    axes = np.eye(3).ravel().tolist()
    data = {
        "parts": ["A", "B"],
        "frames": ["a", "b"],
        "boxes": [[0, 0, 0, 0, 0, *axes, 1, 1, 1], [1, 1, 0, 0, 0, *axes, 1, 1, 1]],
        "pairs": [[0, 1]],
    }
    model = CollisionModel(data)
    far, near = np.eye(4), np.eye(4)
    far[0, 3], near[0, 3] = 2.01, 1.99
    assert model.first_contact({"a": np.eye(4), "b": far}) is None
    assert model.first_contact({"a": np.eye(4), "b": near}) == ("A", "B")
    turned = np.eye(4)
    c = s = np.sqrt(0.5)
    turned[:2, :2] = [[c, -s], [s, c]]
    turned[0, 3] = 2.2  # the corner of the turned box reaches 2.2 - sqrt(2) < 1
    assert model.first_contact({"a": np.eye(4), "b": turned}) == ("A", "B")


def _exact_on_the_way(a, exact, pairs, X) -> bool:
    """Whether the exact meshes touch at any configuration of ``X`` (rows)."""
    T = collision.frames_at(a, X)
    for k in range(len(X)):
        frames = {f: T[f][k] for f in T}
        near = [p for p in pairs if collision._world_boxes_meet(exact, frames, *p)]
        if exact.contacts(frames, near, first=True):
            return True
    return False


def test_a_serial_motion_is_checked_on_the_way():
    """Motions between random poses the boxes call free: wherever the exact meshes touch
    at one of 201 configurations on the straight joint path, ``check_motion`` refused it
    (never a miss), and it refuses few of the others."""
    a, bodies, data, mm = _prepared("two_link_wall", mapped=False)
    kin = a.kinematics()
    guard = CollisionGuard(data, a.runtime["component_frames"], kin.n)
    exact = collision.ExactMeshes(list(bodies), mm)
    pairs = [(data["parts"][i], data["parts"][j]) for i, j in data["pairs"]]
    X = collision.random_configurations(a, 200, np.random.default_rng(11))
    free = [x for x, p in zip(X, guard.first_contacts(X)) if p is None]
    refused = touching = 0
    for x0, x1 in zip(free[0:40:2], free[1:40:2]):
        try:
            guard.check_motion(x0, x1, None, kin.pose)
            said = False
        except CollisionError as e:
            said = True
            assert "% of the way" in e.where and e.parts[0] in data["parts"]
        s = np.linspace(0.0, 1.0, 201)[:, None]
        truth = _exact_on_the_way(a, exact, pairs, x0 + s * (x1 - x0))
        assert said or not truth
        refused += said
        touching += truth
    assert refused - touching <= 2  # false alarms: the grown boxes' price (0 here)


def test_a_closed_loop_motion_is_checked_on_the_way():
    """The five-bar driven between free map points: where the exact meshes touch on the way
    (the passive joints followed in 120 steps), ``actuate`` refuses and says where, with
    nothing moved; the target check alone would have let some of these through."""
    a, bodies, data, mm = _prepared("dual_scara")
    mod = controller("dual_scara")
    kin = a.kinematics()
    exact = collision.ExactMeshes(list(bodies), mm)
    pairs = [(data["parts"][i], data["parts"][j]) for i, j in data["pairs"]]
    free = [i for i, f in enumerate(a.singularity_map["collision_free"]) if f]
    act = kin.actuated
    caught = 0
    for i, j in zip(free[:6], free[-6:][::-1]):
        values = [
            {n: float(a.map_configurations[k][kin.index[n]]) for n in mod.Robot().actuators}
            for k in (i, j)
        ]
        robot = mod.Robot(collisions=False)
        robot.actuate(values[0])
        x0 = robot.joint_values.copy()
        path = [x0]
        for s in np.linspace(0.0, 1.0, 121)[1:]:
            t = path[-1].copy()
            t[act] = x0[act] + s * (a.map_configurations[j][act] - x0[act])
            path.append(robot.kinematics.follow(path[-1], t, robot._rng)[0])
        truth = _exact_on_the_way(a, exact, pairs, np.array(path))
        robot.collisions = True
        try:
            robot.actuate(values[1])
        except mod.CollisionError as e:
            assert "% of the way" in e.where and np.array_equal(robot.joint_values, x0)
            caught += truth
            continue
        assert not truth
    assert caught


@pytest.mark.parametrize("name", ["dual_scara", "arm6"])
def test_one_pose_in_floats_says_what_the_batch_says(name):
    """``move``'s one-pose test (plain floats) and the batched one (numpy): the same frames
    (to 1e-12) and the same first pair at 300 random poses."""
    a, _, data, _ = _prepared(name)
    guard = CollisionGuard(data, a.runtime["component_frames"], len(a.home))
    X = collision.random_configurations(a, 300, np.random.default_rng(5))
    T = guard.poses(X)
    for k, x in enumerate(X[:30]):
        F = np.array(guard.single.frames(x)).reshape(-1, 3, 4)
        assert np.abs(F - T[k][:, :3, :]).max() < 1e-12
    assert [guard.single.first_contact(x) for x in X] == guard.model.first_contacts(T)


def test_a_trajectory_is_checked_between_its_steps():
    """Trajectories of the 6-joint arm between random poses the boxes call free, two steps
    per segment (the planned configurations, ``PathFollower``'s: unwrapped, the motors
    straight from one to the next): wherever
    the exact meshes touch at one of 101 configurations between the steps,
    ``trajectory`` refused it (never a miss), though at some of those both steps are free
    (a check of the steps alone let them through); it refuses few of the others."""
    a, bodies, data, mm = _prepared("arm6", mapped=False)
    mod = controller("arm6")
    kin = a.kinematics()
    guard = CollisionGuard(data, a.runtime["component_frames"], kin.n)
    exact = collision.ExactMeshes(list(bodies), mm)
    pairs = [(data["parts"][i], data["parts"][j]) for i, j in data["pairs"]]
    X = collision.random_configurations(a, 200, np.random.default_rng(11))
    free = [x for x, p in zip(X, guard.first_contacts(X)) if p is None]
    refused = touching = between = tried = 0
    for x0, x1 in zip(free[0:60:2], free[1:60:2]):
        robot = mod.Robot(collisions=False)
        robot.actuate({n: float(x0[kin.index[n]]) for n in robot.actuators})
        waypoints = [robot.pose, kin.pose(x1)]
        try:
            path = robot.trajectory(waypoints, steps=2)
        except mod.MperlError:
            continue  # a branch switch or a singularity on the line: not this test's
        planned = mod.PathFollower(robot)
        planned.follow([np.asarray(w, dtype=float) for w in waypoints], 2)
        steps = np.array(planned.configurations)  # (the path's values, not wrapped)
        assert np.allclose(
            np.cos(steps[:, kin.actuated]), [list(map(np.cos, d.values())) for d in path]
        )
        s = np.linspace(0.0, 1.0, 101)[:, None]
        on_the_way = np.vstack([c0 + s * (c1 - c0) for c0, c1 in zip(steps, steps[1:])])
        truth = _exact_on_the_way(a, exact, pairs, on_the_way)
        robot.collisions = True
        try:
            robot.trajectory(waypoints, steps=2)
            said = False
        except mod.CollisionError as e:
            said = True
            assert "step" in e.where and "near (" in e.where and e.parts[0] in data["parts"]
        assert said or not truth
        tried += 1
        refused += said
        touching += truth
        between += truth and all(p is None for p in guard.first_contacts(steps))
    assert between  # the old check of the steps alone missed these
    print(
        f"{tried} trajectories, {touching} touching ({between} between the steps only),"
        f" {refused - touching} false alarms"
    )
    assert refused - touching <= tried // 4  # false alarms: the boxes' slack on a 6R arm
