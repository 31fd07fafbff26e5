// Properties of the page's kinematics, against independent math (run: `node --test web/test`;
// tests/page/test_page_js.py runs it where node is installed).  The page as a whole is
// checked against the compiled controller in tests/page/test_page.py.
import assert from "node:assert/strict";
import { test } from "node:test";
import { Frame, Mechanism, multiply, rotationVector, rpy, solveLinear } from "../src/kinematics.js";

const rz = (a) => [Math.cos(a), -Math.sin(a), 0, 0, Math.sin(a), Math.cos(a), 0, 0, 0, 0, 1, 0, 0, 0, 0, 1];
const tx = (d) => [1, 0, 0, d, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1];
const I = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]];
const rows = (M) => [M.slice(0, 4), M.slice(4, 8), M.slice(8, 12), M.slice(12, 16)];

// A planar two-link arm: R_z(q0) T(1) R_z(q1) T(0.5), and a slide along y in between.
const arm = {
  name: "tip",
  consts: [I, rows(tx(1)), rows([1, 0, 0, 0, 0, 1, 0, 0.2, 0, 0, 1, 0, 0, 0, 0, 1]), rows(tx(0.5))],
  ops: [
    [0, 2, 0, 1, 0],
    [1, 1, 2, 1, 0.1],
    [0, 2, 1, 2, 0.3],
  ],
};

test("a frame is the product of its constants and motions", () => {
  const q = [0.4, -0.7, 0.25];
  const { T } = new Frame(arm, 3).evaluate(q);
  const slide = [1, 0, 0, 0, 0, 1, 0, 0.35, 0, 0, 1, 0, 0, 0, 0, 1];
  let expected = multiply(rz(0.4), tx(1));
  expected = multiply(multiply(expected, slide), arm.consts[2].flat());
  expected = multiply(multiply(expected, rz(2 * -0.7 + 0.3)), tx(0.5));
  T.forEach((v, k) => assert.ok(Math.abs(v - expected[k]) < 1e-12, `entry ${k}`));
});

test("the Jacobian is the derivative of the pose (finite differences)", () => {
  const frame = new Frame(arm, 3);
  const q = [0.4, -0.7, 0.25];
  const { T, J } = frame.evaluate(q, true);
  for (let v = 0; v < 3; v++) {
    const h = 1e-7;
    const p = q.slice();
    p[v] += h;
    const Tp = frame.evaluate(p).T;
    [3, 7, 11].forEach((k, r) => assert.ok(Math.abs((Tp[k] - T[k]) / h - J[r][v]) < 1e-6));
    // angular rate about z: the change of the x axis' angle
    const w = (Math.atan2(Tp[4], Tp[0]) - Math.atan2(T[4], T[0])) / h;
    assert.ok(Math.abs(w - J[5][v]) < 1e-6);
  }
});

test("rotation vectors: a turn about an axis, near zero and near a half turn", () => {
  for (const angle of [1e-9, 0.3, 2.5, Math.PI - 1e-9]) {
    const v = rotationVector(rz(angle));
    assert.ok(Math.abs(v[0]) < 1e-9 && Math.abs(v[1]) < 1e-9);
    assert.ok(Math.abs(Math.abs(v[2]) - angle) < 1e-7, `${angle}: ${v}`);
  }
});

test("roll, pitch, yaw read back from R_z(yaw)·R_y(pitch)·R_x(roll)", () => {
  const [r, p, y] = [0.3, -0.4, 1.2];
  const Rx = [1, 0, 0, 0, 0, Math.cos(r), -Math.sin(r), 0, 0, Math.sin(r), Math.cos(r), 0, 0, 0, 0, 1];
  const Ry = [Math.cos(p), 0, Math.sin(p), 0, 0, 1, 0, 0, -Math.sin(p), 0, Math.cos(p), 0, 0, 0, 0, 1];
  const got = rpy(multiply(multiply(rz(y), Ry), Rx));
  [r, p, y].forEach((x, k) => assert.ok(Math.abs(got[k] - x) < 1e-12));
});

test("linear solve", () => {
  const x = solveLinear([[2, 1], [1, 3]], [3, 5]);
  assert.ok(Math.abs(x[0] - 0.8) < 1e-12 && Math.abs(x[1] - 1.4) < 1e-12);
  assert.equal(solveLinear([[1, 2], [2, 4]], [1, 2]), null);
});

// A five-bar (two unit-length arms from (0,0) and (2,0) meeting in a point), as the model
// data the compiler writes: the passive elbows follow the motors in one assembly mode.
function fiveBar() {
  const arm = (base, motor, elbow) => ({
    name: `arm${motor}`,
    consts: [rows(base), rows(tx(1)), rows(tx(1))],
    ops: [
      [0, 2, motor, 1, 0],
      [0, 2, elbow, 1, 0],
    ],
  });
  const variables = ["a", "e", "b", "f"].map((name, k) => ({
    name,
    role: k % 2 ? "passive" : "actuated",
    lo: -Math.PI,
    hi: Math.PI,
    unit: "rad",
  }));
  variables[0].lo = variables[2].lo = -Math.PI / 2;
  variables[0].hi = variables[2].hi = Math.PI / 2;
  return new Mechanism({
    variables,
    frames: [arm(identity4(), 0, 1), arm(multiply(tx(2), rz(Math.PI)), 2, 3)],
    closures: [{ kind: "position", a: 0, b: 1, vertex: "tip" }],
    end_effector: 0,
    component_frames: [],
    home: [],
  });
}

function identity4() {
  return [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1];
}

test("the five-bar's tip follows the motors in the mode it is in", () => {
  const mech = fiveBar();
  const elbows = (q) => [
    [Math.cos(q[0]), Math.sin(q[0])],
    [2 + Math.cos(Math.PI + q[2]), Math.sin(Math.PI + q[2])],
  ];
  // The mode: on which side of the line between the elbows the tip is.
  const side = (q) => {
    const [[ax, ay], [bx, by]] = elbows(q);
    const T = mech.pose(q);
    return Math.sign((bx - ax) * (T[7] - ay) - (by - ay) * (T[3] - ax));
  };
  const solved = mech.assemble([1.2, -1, -1.2, 1], [1.2, -1.2]);
  assert.ok(solved.ok);
  const moved = mech.follow(solved.q, [0.6, -1.0]);
  assert.ok(moved.reached);
  // Closed form: the tip at unit distance from both elbows, on the same side as before.
  const T = mech.pose(moved.q);
  for (const [x, y] of elbows(moved.q)) assert.ok(Math.abs(Math.hypot(T[3] - x, T[7] - y) - 1) < 1e-9);
  assert.equal(side(moved.q), side(solved.q));
  // Elbows 2.8 apart cannot meet: the mechanism stays where it was.
  const refused = mech.follow(moved.q, [Math.PI / 2 - 0.01, Math.PI / 2 - 0.01]);
  assert.equal(refused.reached, false);
  assert.deepEqual(refused.q, moved.q);
});
