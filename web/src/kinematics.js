// The robot's kinematics in the page: the controller's model, read as data (the same dict as
// the generated controller's MODEL; see mperl_compiler/runtime/core.py), not re-derived.
//
// A frame is M0 · op1(q) · M1 · op2(q) · ... · Mk: constant 4x4 matrices (row-major arrays of
// 16) between elementary motions [kind (0 rotation, 1 translation), axis, variable, coeff,
// offset], each by coeff * q[variable] + offset along or about a local axis.  A closure says
// what two frames must agree on.  The passive joints follow the motors by Newton steps
// (bounded Levenberg-Marquardt, as runtime/core.py's solve_least_squares) from the current
// configuration, so the assembly mode is the one the mechanism is in.

const ROT = 0;
const TWO_PI = 2 * Math.PI;
const MAX_STEP = 2.0; // largest change of one variable in one solver step (rad or m)
export const FOLLOW_TOL = 1e-6; // intermediate steps only stay on the branch
const STEP = 0.05; // the motors move in steps of at most this share of their ranges
const MAX_STEPS = 60;
const MAX_PASSIVE_STEP = 0.2; // rad or m: the most a passive joint may move in one step

export function identity() {
  return [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1];
}

export function multiply(A, B) {
  const C = new Array(16);
  for (let i = 0; i < 4; i++) {
    for (let j = 0; j < 4; j++) {
      C[4 * i + j] =
        A[4 * i] * B[j] + A[4 * i + 1] * B[4 + j] + A[4 * i + 2] * B[8 + j] + A[4 * i + 3] * B[12 + j];
    }
  }
  return C;
}

function isIdentity(M) {
  const I = identity();
  return M.every((v, k) => v === I[k]);
}

/** A frame of the model, compiled once: its constants flattened, identities skipped. */
export class Frame {
  constructor(data, n) {
    this.name = data.name;
    this.consts = data.consts.map((m) => m.flat());
    this.skip = this.consts.map(isIdentity);
    this.ops = data.ops;
    this.n = n;
    this.parent = data.parent === undefined ? -1 : data.parent;
  }

  /** Pose (16, row-major) at q and, if asked, the geometric Jacobian (6 rows of n). */
  evaluate(q, jacobian = false) {
    let T = this.consts[0].slice();
    const records = [];
    this.ops.forEach(([kind, axis, v, coeff, offset], k) => {
      const value = coeff * q[v] + offset;
      const w = [T[axis], T[4 + axis], T[8 + axis]];
      if (kind === ROT) {
        if (jacobian) records.push([kind, v, coeff, w, [T[3], T[7], T[11]]]);
        const a = (axis + 1) % 3;
        const b = (axis + 2) % 3;
        const c = Math.cos(value);
        const s = Math.sin(value);
        for (let r = 0; r < 3; r++) {
          const ca = T[4 * r + a];
          const cb = T[4 * r + b];
          T[4 * r + a] = c * ca + s * cb;
          T[4 * r + b] = c * cb - s * ca;
        }
      } else {
        if (jacobian) records.push([kind, v, coeff, w, null]);
        for (let r = 0; r < 3; r++) T[4 * r + 3] += value * w[r];
      }
      if (!this.skip[k + 1]) T = multiply(T, this.consts[k + 1]);
    });
    if (!jacobian) return { T, J: null };
    const J = Array.from({ length: 6 }, () => new Float64Array(this.n));
    const p = [T[3], T[7], T[11]];
    for (const [kind, v, coeff, w, o] of records) {
      if (kind === ROT) {
        const d = [p[0] - o[0], p[1] - o[1], p[2] - o[2]];
        J[0][v] += coeff * (w[1] * d[2] - w[2] * d[1]);
        J[1][v] += coeff * (w[2] * d[0] - w[0] * d[2]);
        J[2][v] += coeff * (w[0] * d[1] - w[1] * d[0]);
        for (let r = 0; r < 3; r++) J[3 + r][v] += coeff * w[r];
      } else {
        for (let r = 0; r < 3; r++) J[r][v] += coeff * w[r];
      }
    }
    return { T, J };
  }
}

/** Rotation vector (axis times angle) of the 3x3 rotation part of a row-major 4x4. */
export function rotationVector(M) {
  const s = [M[9] - M[6], M[2] - M[8], M[4] - M[1]];
  const cos = Math.max(-1, Math.min(1, (M[0] + M[5] + M[10] - 1) / 2));
  const sin = 0.5 * Math.hypot(s[0], s[1], s[2]);
  const angle = Math.atan2(sin, cos);
  if (sin < 1e-7 && cos < 0) {
    // Near a half turn: the axis from R + I = 2 u uᵀ.
    const d = [M[0] + 1, M[5] + 1, M[10] + 1];
    const k = d.indexOf(Math.max(...d));
    const u = [M[k] + (k === 0 ? 1 : 0), M[4 + k] + (k === 1 ? 1 : 0), M[8 + k] + (k === 2 ? 1 : 0)];
    const norm = Math.hypot(u[0], u[1], u[2]) * (u[0] * s[0] + u[1] * s[1] + u[2] * s[2] < 0 ? -1 : 1);
    return u.map((x) => (x / norm) * angle);
  }
  const scale = sin < 1e-7 ? 0.5 + (angle * angle) / 12 : angle / (2 * sin);
  return s.map((x) => x * scale);
}

function transposeTimes(Ta, Tb) {
  // Ra · Rbᵀ as a row-major 4x4 (translation zero).
  const M = identity();
  for (let i = 0; i < 3; i++) {
    for (let j = 0; j < 3; j++) {
      M[4 * i + j] = Ta[4 * i] * Tb[4 * j] + Ta[4 * i + 1] * Tb[4 * j + 1] + Ta[4 * i + 2] * Tb[4 * j + 2];
    }
  }
  return M;
}

/** The mechanism: variables, frames, closures and the solver of its passive joints. */
export class Mechanism {
  constructor(model) {
    this.variables = model.variables;
    this.n = model.variables.length;
    this.lo = model.variables.map((v) => v.lo);
    this.hi = model.variables.map((v) => v.hi);
    this.periodic = model.variables.map((v) => v.unit === "rad" && v.hi - v.lo >= TWO_PI - 1e-9);
    this.actuated = [];
    this.passive = [];
    model.variables.forEach((v, i) => {
      if (v.role === "actuated") this.actuated.push(i);
      else if (v.role === "passive" || v.role === "sensed") this.passive.push(i);
    });
    this.frames = model.frames.map((f) => new Frame(f, this.n));
    this.closures = model.closures;
    this.ee = model.end_effector;
    this.tol = model.tolerance === undefined ? 1e-10 : model.tolerance;
    this.redundant = Boolean(model.redundant_actuation);
    this.components = model.component_frames.map((f) => new Frame(f, this.n));
  }

  pose(q) {
    return this.frames[this.ee].evaluate(q).T;
  }

  /** World poses of every component frame (each relative to its parent, parents first). */
  componentPoses(q) {
    const poses = [];
    for (const frame of this.components) {
      const T = frame.evaluate(q).T;
      poses.push(frame.parent < 0 ? T : multiply(poses[frame.parent], T));
    }
    return poses;
  }

  /** Stacked closure residuals and their Jacobian rows at q. */
  residual(q, jacobian = true) {
    const cache = new Map();
    const at = (k) => {
      if (!cache.has(k)) cache.set(k, this.frames[k].evaluate(q, jacobian));
      return cache.get(k);
    };
    const r = [];
    const J = [];
    for (const c of this.closures) {
      const A = at(c.a);
      const B = at(c.b);
      for (let i = 0; i < 3; i++) {
        r.push(A.T[4 * i + 3] - B.T[4 * i + 3]);
        if (jacobian) J.push(A.J[i].map((x, v) => x - B.J[i][v]));
      }
      if (c.kind === "pose") {
        // log(Ra·Rbᵀ); its derivative is the difference of the angular rates (to first order,
        // which Newton needs only near the solution).
        const e = rotationVector(transposeTimes(A.T, B.T));
        for (let i = 0; i < 3; i++) {
          r.push(e[i]);
          if (jacobian) J.push(A.J[3 + i].map((x, v) => x - B.J[3 + i][v]));
        }
      } else if (c.kind === "position+axis") {
        const ax = c.axis === undefined ? 2 : c.axis;
        const za = [A.T[ax], A.T[4 + ax], A.T[8 + ax]];
        const zb = [B.T[ax], B.T[4 + ax], B.T[8 + ax]];
        for (let i = 0; i < 3; i++) r.push(za[i] - zb[i]);
        if (jacobian) {
          // d z / dt = ω × z: rows of -[z]× · Jω.
          const cross = (z, Jw) => [
            Jw[2].map((x, v) => z[1] * x - z[2] * Jw[1][v]).map((x) => -x),
            Jw[0].map((x, v) => z[2] * x - z[0] * Jw[2][v]).map((x) => -x),
            Jw[1].map((x, v) => z[0] * x - z[1] * Jw[0][v]).map((x) => -x),
          ];
          const ca = cross(za, A.J.slice(3));
          const cb = cross(zb, B.J.slice(3));
          for (let i = 0; i < 3; i++) J.push(ca[i].map((x, v) => x - cb[i][v]));
        }
      }
    }
    return { r, J };
  }

  closureError(q) {
    const { r } = this.residual(q, false);
    return r.reduce((m, x) => Math.max(m, Math.abs(x)), 0);
  }

  /** Bounded Levenberg-Marquardt on the passive joints of q (the actuators held). */
  solvePassive(q0, tol) {
    const idx = this.passive;
    let x = q0.slice();
    let { r, J } = this.residual(x);
    let cost = dot(r, r);
    let lam = 1e-6;
    for (let iter = 0; iter < 60; iter++) {
      const err = maxAbs(r);
      if (err < tol) return { q: x, err, ok: true };
      // Gradient gᵢ = Σ J[k][i] r[k]; a variable at a bound pushed outward is held.
      const g = idx.map((v) => J.reduce((s, row, k) => s + row[v] * r[k], 0));
      const free = idx.filter((v, k) => {
        if (this.periodic[v]) return true;
        return !((x[v] <= this.lo[v] && g[k] > 0) || (x[v] >= this.hi[v] && g[k] < 0));
      });
      const m = free.length;
      const H = free.map((a) => free.map((b) => J.reduce((s, row) => s + row[a] * row[b], 0)));
      const rhs = free.map((a) => -J.reduce((s, row, k) => s + row[a] * r[k], 0));
      let accepted = false;
      for (let attempt = 0; attempt < 10; attempt++) {
        const A = H.map((row, i) => row.map((h, j) => (i === j ? h + lam * (1 + h) : h)));
        const step = solveLinear(A, rhs.slice());
        if (step === null) {
          lam *= 10;
          continue;
        }
        const biggest = maxAbs(step);
        const shrink = biggest > MAX_STEP ? MAX_STEP / biggest : 1;
        const trial = x.slice();
        for (let i = 0; i < m; i++) {
          const v = free[i];
          let value = x[v] + step[i] * shrink;
          if (this.periodic[v]) value = this.lo[v] + mod(value - this.lo[v], TWO_PI);
          else value = Math.min(this.hi[v], Math.max(this.lo[v], value));
          trial[v] = value;
        }
        const next = this.residual(trial);
        const c = dot(next.r, next.r);
        if (c < cost) {
          x = trial;
          ({ r, J } = next);
          cost = c;
          lam = Math.max(lam / 5, 1e-12);
          accepted = true;
          break;
        }
        lam *= 6;
        if (lam > 1e8) break;
      }
      if (!accepted) break;
    }
    const err = maxAbs(r);
    return { q: x, err, ok: err < tol };
  }

  /** Assemble ``values`` (actuator values, in the order of ``actuated``) from q. */
  assemble(q, values, tol = this.tol) {
    const start = q.slice();
    this.actuated.forEach((v, k) => (start[v] = values[k]));
    if (this.closures.length === 0 || this.passive.length === 0) {
      const err = this.closures.length ? this.closureError(start) : 0;
      return { q: start, err, ok: err < 1e-7 };
    }
    return this.solvePassive(start, tol);
  }

  /**
   * Move the motors from q to ``values`` as the real mechanism would: in steps of at most 5 %
   * of their ranges, the passive joints following (``step``), a failed step halved (as
   * runtime/core.py's ``continuation``).  Where the steps become 64 times finer than planned
   * the motors cannot take the mechanism there: ``reached`` is false and ``q`` is where it
   * was, as the controller refuses such a move (AssemblyError) and leaves the robot where it
   * is; dragging a slider, the last value the mechanism took is where it stops.
   */
  follow(q, values) {
    const a0 = this.actuated.map((v) => q[v]);
    if (this.redundant || this.closures.length === 0 || this.passive.length === 0) {
      // Redundant actuation (more motors than freedoms): values between two assemblies do not
      // assemble, so there is no path to follow; solve from here at once.
      const s = this.assemble(q, values);
      return s.ok ? { q: s.q, err: s.err, reached: true } : { q, err: s.err, reached: false };
    }
    const span = this.actuated.map((v) => (Number.isFinite(this.hi[v] - this.lo[v]) ? this.hi[v] - this.lo[v] : 1));
    const ratio = Math.max(...values.map((a, k) => Math.abs(a - a0[k]) / (STEP * span[k])));
    const n = Math.min(MAX_STEPS, Math.max(1, Math.ceil(ratio)));
    let state = q;
    let done = 0;
    let h = 1 / n;
    let err = 0;
    while (done < 1 - 1e-12) {
      h = Math.min(h, 1 - done);
      const last = done + h >= 1 - 1e-12;
      const target = last ? values : a0.map((a, k) => a + (values[k] - a) * (done + h));
      const s = this.step(state, target, last ? this.tol : FOLLOW_TOL);
      if (s.ok) {
        state = s.q;
        err = s.err;
        done += h;
        h = Math.min(2 * h, 1 / n);
      } else {
        h /= 2;
        if (h < 1 / (64 * n)) return { q, err: s.err, reached: false };
      }
    }
    return { q: state, err, reached: true };
  }

  /**
   * One step of the motors from the assembled ``state`` to ``target``: the passive joints
   * predicted along the mechanism's tangent (first order: J_passive · dp = -J_actuated · da),
   * then corrected by Newton.  A correction as large as the step itself means Newton fell onto
   * another branch of the mechanism (another assembly mode): the step is refused.
   */
  step(state, target, tol) {
    const { J } = this.residual(state);
    const da = this.actuated.map((v, k) => target[k] - state[v]);
    const b = J.map((row) => -this.actuated.reduce((s, v, k) => s + row[v] * da[k], 0));
    const P = this.passive;
    const H = P.map((i) => P.map((j) => J.reduce((s, row) => s + row[i] * row[j], i === j ? 1e-12 : 0)));
    const dp = solveLinear(H, P.map((i) => J.reduce((s, row, k) => s + row[i] * b[k], 0))) || P.map(() => 0);
    const predicted = state.slice();
    this.actuated.forEach((v, k) => (predicted[v] = target[k]));
    P.forEach((v, k) => {
      const value = state[v] + dp[k];
      predicted[v] = this.periodic[v] ? value : Math.min(this.hi[v], Math.max(this.lo[v], value));
    });
    // Near a singularity the tangent is steep: a large predicted turn is a step too long to
    // tell the branches apart (halved by ``follow``).
    if (maxAbs(dp) > MAX_PASSIVE_STEP) return { q: state, err: Infinity, ok: false };
    const s = this.solvePassive(predicted, tol);
    if (!s.ok) return s;
    const moved = Math.max(maxAbs(da), maxAbs(dp));
    const corrected = P.reduce((m, v) => Math.max(m, Math.abs(angleDiff(s.q[v] - predicted[v], this.periodic[v]))), 0);
    return { ...s, ok: corrected <= 0.5 * moved + 10 * FOLLOW_TOL };
  }
}

function angleDiff(d, periodic) {
  return periodic ? d - TWO_PI * Math.round(d / TWO_PI) : d;
}

function dot(a, b) {
  return a.reduce((s, x, i) => s + x * b[i], 0);
}

function maxAbs(a) {
  return a.reduce((m, x) => Math.max(m, Math.abs(x)), 0);
}

function mod(a, b) {
  return ((a % b) + b) % b;
}

/** Solve A x = b (Gaussian elimination, partial pivoting); null where A is singular. */
export function solveLinear(A, b) {
  const n = b.length;
  for (let c = 0; c < n; c++) {
    let p = c;
    for (let i = c + 1; i < n; i++) if (Math.abs(A[i][c]) > Math.abs(A[p][c])) p = i;
    if (!(Math.abs(A[p][c]) > 1e-300)) return null;
    [A[c], A[p]] = [A[p], A[c]];
    [b[c], b[p]] = [b[p], b[c]];
    for (let i = c + 1; i < n; i++) {
      const f = A[i][c] / A[c][c];
      if (f === 0) continue;
      for (let j = c; j < n; j++) A[i][j] -= f * A[c][j];
      b[i] -= f * b[c];
    }
  }
  const x = new Array(n).fill(0);
  for (let i = n - 1; i >= 0; i--) {
    let s = b[i];
    for (let j = i + 1; j < n; j++) s -= A[i][j] * x[j];
    x[i] = s / A[i][i];
  }
  return x;
}

/** Roll, pitch, yaw of a pose (the contract's R_z(yaw)·R_y(pitch)·R_x(roll)). */
export function rpy(T) {
  const pitch = Math.atan2(-T[8], Math.hypot(T[9], T[10]));
  return [Math.atan2(T[9], T[10]), pitch, Math.atan2(T[4], T[0])];
}
