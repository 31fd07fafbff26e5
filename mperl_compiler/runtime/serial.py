"""Numeric inverse kinematics of serial arms at the cost of straight-line code.

A serial arm (no closures, no
closed-form legs) whose end-effector frame is moved only by joints inverse kinematics may
steer is solved here instead of by the general block solver (``solve_least_squares``), whose
every iteration builds batched arrays.  One iteration here is:

* the frame's pose and geometric Jacobian from the generated straight-line function (plain
  floats; ``_chain`` is the same product of motions in plain floats where the compiler has
  not generated one);
* the error in plain floats: the position, and for a pose the rotation vector of
  ``R_target·Rᵀ`` (world frame, so the geometric Jacobian's ``ω`` rows are its derivative
  at the solution);
* one damped step ``Δq = Jᵀ (J Jᵀ + λ I)⁻¹ e`` -- a 6x6 (or, for a point, 3x3) solve however
  many joints there are, in plain floats too (``_gram6``/``_solve6``: the Gram matrix
  summed column by column, LDLᵀ written out); at this size numpy's per-call cost is four
  times the arithmetic.

Damping follows the error (``λ = μ·|e|² + λ₀``, Sugihara's choice, so the step is
Gauss–Newton near the solution and converges quadratically); a step that does not lower the
error is undone and ``μ`` grows tenfold.  Joints with limits are held inside them (the step
ends at a limit); full-turn joints (range ≥ 2π) turn freely and are wrapped at the end to
the representative inside their limits nearest the start.

Starts: the current configuration; where that fails, the samples of a table (Halton points
of the joint ranges with their poses, made on first use) whose poses are nearest the
target, spread out; then Halton seeds.  A start whose error does not fall to ``STALL`` of
itself in ``STALL_EVERY`` iterations is given up.  A target none of them reaches is missed
by the best start taken on to its least-squares minimum (``Unreachable`` says by how much).

Nearest (contract §4), what it means for an arm solved numerically -- precisely:

1. The answer is a solution (its error below the tolerance, inside the limits) and never
   farther from the start than the first solution found (the descent from the start,
   where it converges): every later candidate replaces it only when strictly nearer.
2. A first solution within ``NEAR`` (0.5, joint-space norm) of the start is returned as it
   is: for the small moves of everyday use, the solution the damped descent reaches from
   the start is taken to be the nearest (very probably, not proven).
3. Otherwise the search is bounded: the start mirrored away from the first solution, and
   ``NEAR_STARTS`` (6) table samples inside the ball about the start that the first solution
   bounds (any nearer solution lies in it), nearest the target's pose first and at least
   ``AVOID`` from the first solution and from each other; a descent whose iterate leaves
   that ball by ``BALL`` is given up (it is heading for a farther solution).  For a
   redundant arm the best is then slid along its self-motion towards the start (steps in
   the null space of the Jacobian, each polished back onto the target) to within ~1e-3 of
   a local minimum of the distance along it.
4. So it is the nearest of all solutions wherever those starts fall into every nearer
   solution's basin -- not a guarantee: on random arms 0-3 of 40 answers from home were
   farther than the target's own configuration (to 1e-3 on the redundant ones;
   ``tests/runtime/test_nearest_serial.py`` allows at most 3 of 40, and checks item 1
   exactly); a UR-type arm's closed form
   (``analytic6r.py``) compares all its solutions instead, and is exact.

Distances are the joints' travel, the short way only across the ends of a range of exactly
one turn (a joint spanning two turns travels 3π as 3π).
"""

from __future__ import annotations

import math

import numpy as np

from .closed_form import solver

TWO_PI = 2.0 * math.pi
SERIAL_MAX_STEP = 1.0  # largest change of one joint in one step (rad, or m per unit reach)
SERIAL_ITERATIONS = 40  # iterations of one start before it is given up
SERIAL_MU = 0.1  # the damping per squared error at the start of a descent
STALL = 0.3  # a start whose error does not fall below this share in STALL_EVERY stops
STALL_EVERY = 5  # iterations between those checks
NEAR_STARTS = 6  # table starts looking for a nearer solution
SPREAD = 8  # the starts are spread out among this many times as many nearest samples
AVOID = 0.5  # table starts this near a known solution (joint space) are in its basin
NEAR = 0.5  # a first solution this near the start (joint-space norm) is taken as it is
BALL = 1.1  # a search start whose iterate goes this much farther than the best is given up
SETTLED = 1e-6  # a search descent this near its solution is judged by where it ends ...
SETTLED_GAP = 1e-4  # ... which lies no more than this away (joint-space norm)
NEAR_SLIDES = 4  # steps of a redundant arm's slide towards the start
TABLE_SIZE = 4096  # sample configurations whose poses give starts near a target
TABLE_STARTS = 16  # of them, the starts tried for one target (nearest pose first)


def _spread(candidates: np.ndarray, count: int, avoid: list) -> list:
    """The first ``count`` of ``candidates`` (joint vectors, rows, best first) none of which
    lies within ``AVOID`` of one taken before it or of one in ``avoid``."""
    limit = AVOID * AVOID
    free = np.ones(len(candidates), dtype=bool)
    for a in avoid:
        free &= ((candidates - a) ** 2).sum(1) >= limit
    # every pair's squared distance at once (one product), then a greedy pass over rows
    sq = np.einsum("ij,ij->i", candidates, candidates)
    far = (sq[:, None] + sq[None, :] - 2.0 * (candidates @ candidates.T)) >= limit
    taken: list = []
    while len(taken) < count and len(candidates):
        i = int(free.argmax())  # the best one still free
        if not free[i]:
            break
        taken.append(i)
        free &= far[i]
    return candidates[taken].tolist()


def _halton(count: int, dims: int) -> np.ndarray:
    """The first ``count`` points of the Halton sequence in ``[0, 1)^dims`` (skipping the
    first, which is 0): well spread for any count, and the same every time."""
    primes = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53, 59, 61, 67, 71]
    out = np.zeros((count, dims))
    index = np.arange(1, count + 1)
    for d in range(dims):
        base = primes[d % len(primes)]
        k, f = index.copy(), 1.0
        while k.any():
            f /= base
            out[:, d] += f * (k % base)
            k //= base
    return out


# The damped step's small solves, written out (generated once by a script; one LM step in
# numpy calls costs four times as much as these lines at this size).  The Gram matrix is kept
# apart from the solve: a rejected step (more damping) and a step re-solved at the limits
# (the held columns' share subtracted) reuse it.
def _gram3(cols) -> list[float]:
    """The lower triangle of ``J Jᵀ`` (row by row) for the position (3) rows of the Jacobian
    columns ``cols`` (``(variable, vx, vy, vz, wx, wy, wz)`` each), summed column by column."""
    a00 = a10 = a11 = a20 = a21 = a22 = 0.0
    for _, j0, j1, j2, _, _, _ in cols:
        a00 += j0 * j0
        a10 += j1 * j0
        a11 += j1 * j1
        a20 += j2 * j0
        a21 += j2 * j1
        a22 += j2 * j2
    return [a00, a10, a11, a20, a21, a22]


def _solve3(gram: list[float], cols, e, lam: float) -> list[float]:
    """``Jᵀ (J Jᵀ + λ I)⁻¹ e`` for the columns ``cols`` whose ``_gram3`` is ``gram``: LDLᵀ and
    two substitutions written out (every pivot of ``J Jᵀ + λ I`` is at least ``λ``; a smaller
    one is rounding, or a NaN, and is raised to ``λ``)."""
    a00, a10, a11, a20, a21, a22 = gram
    e0, e1, e2 = e[:3]
    d0 = a00 + lam
    if not d0 > lam:
        d0 = lam
    l10 = a10 / d0
    d1 = a11 + lam - l10 * a10
    if not d1 > lam:
        d1 = lam
    l20 = a20 / d0
    u21 = a21 - l20 * a10
    l21 = u21 / d1
    d2 = a22 + lam - l20 * a20 - l21 * u21
    if not d2 > lam:
        d2 = lam
    z1 = e1 - l10 * e0
    z2 = e2 - l20 * e0 - l21 * z1
    y2 = z2 / d2
    y1 = z1 / d1 - l21 * y2
    y0 = e0 / d0 - l10 * y1 - l20 * y2
    return [j0 * y0 + j1 * y1 + j2 * y2 for _, j0, j1, j2, _, _, _ in cols]


def _gram6(cols) -> list[float]:
    """The lower triangle of ``J Jᵀ`` (row by row) for the pose (6) rows of the Jacobian
    columns ``cols`` (``(variable, vx, vy, vz, wx, wy, wz)`` each), summed column by column."""
    a00 = a10 = a11 = a20 = a21 = a22 = a30 = a31 = a32 = a33 = a40 = a41 = a42 = a43 = a44 = (
        a50
    ) = a51 = a52 = a53 = a54 = a55 = 0.0
    for _, j0, j1, j2, j3, j4, j5 in cols:
        a00 += j0 * j0
        a10 += j1 * j0
        a11 += j1 * j1
        a20 += j2 * j0
        a21 += j2 * j1
        a22 += j2 * j2
        a30 += j3 * j0
        a31 += j3 * j1
        a32 += j3 * j2
        a33 += j3 * j3
        a40 += j4 * j0
        a41 += j4 * j1
        a42 += j4 * j2
        a43 += j4 * j3
        a44 += j4 * j4
        a50 += j5 * j0
        a51 += j5 * j1
        a52 += j5 * j2
        a53 += j5 * j3
        a54 += j5 * j4
        a55 += j5 * j5
    return [
        a00,
        a10,
        a11,
        a20,
        a21,
        a22,
        a30,
        a31,
        a32,
        a33,
        a40,
        a41,
        a42,
        a43,
        a44,
        a50,
        a51,
        a52,
        a53,
        a54,
        a55,
    ]


def _solve6(gram: list[float], cols, e, lam: float) -> list[float]:
    """``Jᵀ (J Jᵀ + λ I)⁻¹ e`` for the columns ``cols`` whose ``_gram6`` is ``gram``: LDLᵀ and
    two substitutions written out (every pivot of ``J Jᵀ + λ I`` is at least ``λ``; a smaller
    one is rounding, or a NaN, and is raised to ``λ``)."""
    (
        a00,
        a10,
        a11,
        a20,
        a21,
        a22,
        a30,
        a31,
        a32,
        a33,
        a40,
        a41,
        a42,
        a43,
        a44,
        a50,
        a51,
        a52,
        a53,
        a54,
        a55,
    ) = gram
    e0, e1, e2, e3, e4, e5 = e
    d0 = a00 + lam
    if not d0 > lam:
        d0 = lam
    l10 = a10 / d0
    d1 = a11 + lam - l10 * a10
    if not d1 > lam:
        d1 = lam
    l20 = a20 / d0
    u21 = a21 - l20 * a10
    l21 = u21 / d1
    d2 = a22 + lam - l20 * a20 - l21 * u21
    if not d2 > lam:
        d2 = lam
    l30 = a30 / d0
    u31 = a31 - l30 * a10
    l31 = u31 / d1
    u32 = a32 - l30 * a20 - l31 * u21
    l32 = u32 / d2
    d3 = a33 + lam - l30 * a30 - l31 * u31 - l32 * u32
    if not d3 > lam:
        d3 = lam
    l40 = a40 / d0
    u41 = a41 - l40 * a10
    l41 = u41 / d1
    u42 = a42 - l40 * a20 - l41 * u21
    l42 = u42 / d2
    u43 = a43 - l40 * a30 - l41 * u31 - l42 * u32
    l43 = u43 / d3
    d4 = a44 + lam - l40 * a40 - l41 * u41 - l42 * u42 - l43 * u43
    if not d4 > lam:
        d4 = lam
    l50 = a50 / d0
    u51 = a51 - l50 * a10
    l51 = u51 / d1
    u52 = a52 - l50 * a20 - l51 * u21
    l52 = u52 / d2
    u53 = a53 - l50 * a30 - l51 * u31 - l52 * u32
    l53 = u53 / d3
    u54 = a54 - l50 * a40 - l51 * u41 - l52 * u42 - l53 * u43
    l54 = u54 / d4
    d5 = a55 + lam - l50 * a50 - l51 * u51 - l52 * u52 - l53 * u53 - l54 * u54
    if not d5 > lam:
        d5 = lam
    z1 = e1 - l10 * e0
    z2 = e2 - l20 * e0 - l21 * z1
    z3 = e3 - l30 * e0 - l31 * z1 - l32 * z2
    z4 = e4 - l40 * e0 - l41 * z1 - l42 * z2 - l43 * z3
    z5 = e5 - l50 * e0 - l51 * z1 - l52 * z2 - l53 * z3 - l54 * z4
    y5 = z5 / d5
    y4 = z4 / d4 - l54 * y5
    y3 = z3 / d3 - l43 * y4 - l53 * y5
    y2 = z2 / d2 - l32 * y3 - l42 * y4 - l52 * y5
    y1 = z1 / d1 - l21 * y2 - l31 * y3 - l41 * y4 - l51 * y5
    y0 = e0 / d0 - l10 * y1 - l20 * y2 - l30 * y3 - l40 * y4 - l50 * y5
    return [
        j0 * y0 + j1 * y1 + j2 * y2 + j3 * y3 + j4 * y4 + j5 * y5
        for _, j0, j1, j2, j3, j4, j5 in cols
    ]


_SMALL = {3: (_gram3, _solve3), 6: (_gram6, _solve6)}


@solver("serial")
class SerialArm:
    """Fast numeric inverse kinematics of one serial arm (see the module docstring)."""

    def __init__(self, kin):
        self.kin = kin
        frame = kin.frames[kin.ee]
        self.joints = list(frame.variables)  # every variable moving the end effector
        self.n = len(self.joints)
        lo, hi = kin.lo[self.joints], kin.hi[self.joints]
        self.lo, self.hi = lo.tolist(), hi.tolist()
        self.turns = kin.periodic[self.joints].tolist()  # full-turn joints: no limit inside
        # Only a range of exactly one turn may be crossed "the short way" (the joint's two
        # ends are one angle); a longer range is travelled as it is (3π is not π).
        self.short = [t and h - lo_ <= TWO_PI + 1e-9 for t, lo_, h in zip(self.turns, lo, hi)]
        # The limits a step must end at (none for full-turn joints).
        self._bounded = [None if t else (a, b) for t, a, b in zip(self.turns, self.lo, self.hi)]
        self._turns = np.asarray(self.turns, dtype=bool)
        self.fast = frame.fast or self._chain
        self._consts = [np.asarray(m, dtype=float)[:3].tolist() for m in frame.consts]
        self._ops = frame.ops
        # A length scale (the arm's reach) for damping and steps of prismatic joints.
        reach = sum(float(np.linalg.norm(np.asarray(m)[:3, 3])) for m in frame.consts)
        reach += sum(
            float(hi[k] - lo[k])
            for k, j in enumerate(self.joints)
            if any(op[0] == 1 and op[2] == j for op in frame.ops) and math.isfinite(hi[k] - lo[k])
        )
        self.reach = max(reach, 1e-3)
        self.floor = 1e-12 * self.reach**2  # λ₀: keeps J Jᵀ + λ I invertible at singularities
        self.longest = SERIAL_MAX_STEP * self.reach
        span = np.where(kin.periodic[self.joints], TWO_PI, hi - lo)
        base = np.where(kin.periodic[self.joints], -math.pi, lo)
        self.seeds = (base + _halton(64, self.n) * span).tolist()
        self._samples = None  # (joint values, positions, rotations) of ``_table``
        # The Jacobian columns where the last descent ended (a slide step starts there; the
        # columns do not change when full-turn joints are wrapped by whole turns)
        self.last_columns = None

    # ---- the frame in plain floats (where no straight-line code was generated)
    def _chain(self, q):
        """``(p, R, columns)`` as the generated frame functions return them: the product of
        constant matrices and joint motions, one motion at a time, in plain floats."""
        (r00, r01, r02, px), (r10, r11, r12, py), (r20, r21, r22, pz) = self._consts[0]
        records = []
        for k, (kind, axis, var, coeff, offset) in enumerate(self._ops):
            cols = [[r00, r10, r20], [r01, r11, r21], [r02, r12, r22]]
            w = cols[axis]
            value = coeff * q[var] + offset
            if kind == 0:
                records.append((var, coeff, w, px, py, pz))
                c, s = math.cos(value), math.sin(value)
                a, b = cols[(axis + 1) % 3], cols[(axis + 2) % 3]
                na = [c * a[i] + s * b[i] for i in range(3)]
                nb = [c * b[i] - s * a[i] for i in range(3)]
                cols[(axis + 1) % 3], cols[(axis + 2) % 3] = na, nb
            else:
                records.append((var, coeff, w, None, None, None))
                px, py, pz = px + value * w[0], py + value * w[1], pz + value * w[2]
            (r00, r10, r20), (r01, r11, r21), (r02, r12, r22) = cols
            (m00, m01, m02, mx), (m10, m11, m12, my), (m20, m21, m22, mz) = self._consts[k + 1]
            px, py, pz = (
                px + r00 * mx + r01 * my + r02 * mz,
                py + r10 * mx + r11 * my + r12 * mz,
                pz + r20 * mx + r21 * my + r22 * mz,
            )
            r00, r01, r02 = (
                r00 * m00 + r01 * m10 + r02 * m20,
                r00 * m01 + r01 * m11 + r02 * m21,
                r00 * m02 + r01 * m12 + r02 * m22,
            )
            r10, r11, r12 = (
                r10 * m00 + r11 * m10 + r12 * m20,
                r10 * m01 + r11 * m11 + r12 * m21,
                r10 * m02 + r11 * m12 + r12 * m22,
            )
            r20, r21, r22 = (
                r20 * m00 + r21 * m10 + r22 * m20,
                r20 * m01 + r21 * m11 + r22 * m21,
                r20 * m02 + r21 * m12 + r22 * m22,
            )
        columns: dict[int, list[float]] = {}
        for var, coeff, w, ox, oy, oz in records:
            col = columns.setdefault(var, [0.0] * 6)
            if ox is None:
                col[0] += coeff * w[0]
                col[1] += coeff * w[1]
                col[2] += coeff * w[2]
            else:
                dx, dy, dz = px - ox, py - oy, pz - oz
                col[0] += coeff * (w[1] * dz - w[2] * dy)
                col[1] += coeff * (w[2] * dx - w[0] * dz)
                col[2] += coeff * (w[0] * dy - w[1] * dx)
                col[3] += coeff * w[0]
                col[4] += coeff * w[1]
                col[5] += coeff * w[2]
        return (
            (px, py, pz),
            (r00, r01, r02, r10, r11, r12, r20, r21, r22),
            tuple((var, *columns[var]) for var in sorted(columns)),
        )

    # ---- the error
    @staticmethod
    def _error(p, R, target) -> list[float]:
        """Target minus pose: the position (3) and, for a pose, the rotation vector of
        ``R_target·Rᵀ`` (3), in plain floats."""
        tx, ty, tz, T = target
        e = [tx - p[0], ty - p[1], tz - p[2]]
        if T is None:
            return e
        a00, a01, a02, a10, a11, a12, a20, a21, a22 = T
        b00, b01, b02, b10, b11, b12, b20, b21, b22 = R
        # M = R_target · Rᵀ
        m00 = a00 * b00 + a01 * b01 + a02 * b02
        m11 = a10 * b10 + a11 * b11 + a12 * b12
        m22 = a20 * b20 + a21 * b21 + a22 * b22
        m01 = a00 * b10 + a01 * b11 + a02 * b12
        m10 = a10 * b00 + a11 * b01 + a12 * b02
        m02 = a00 * b20 + a01 * b21 + a02 * b22
        m20 = a20 * b00 + a21 * b01 + a22 * b02
        m12 = a10 * b20 + a11 * b21 + a12 * b22
        m21 = a20 * b10 + a21 * b11 + a22 * b12
        sx, sy, sz = m21 - m12, m02 - m20, m10 - m01
        sin = 0.5 * math.sqrt(sx * sx + sy * sy + sz * sz)
        cos = 0.5 * (m00 + m11 + m22 - 1.0)
        if sin < 1e-7 and cos < 0.0:  # half a turn: the axis from M + I = 2·u·uᵀ
            S = np.array(((m00, m01, m02), (m10, m11, m12), (m20, m21, m22))) + np.eye(3)
            i = int(np.argmax(np.diagonal(S)))
            u = S[:, i] / math.sqrt(S[i, i] * 2.0)
            angle = math.atan2(sin, cos)
            return e + (u * angle).tolist()
        angle = math.atan2(sin, cos)
        scale = 0.5 + angle * angle / 12.0 if sin < 1e-7 else angle / (2.0 * sin)
        return e + [sx * scale, sy * scale, sz * scale]

    @staticmethod
    def target(target: np.ndarray):
        """``(x, y, z, rotation row major or None)`` of a point or a 4x4 target."""
        if target.shape == (3,):
            return (*target.tolist(), None)
        rows = target[:3].tolist()
        return (rows[0][3], rows[1][3], rows[2][3], tuple(rows[0][:3] + rows[1][:3] + rows[2][:3]))

    # ---- one start
    def descend(
        self,
        q: list[float],
        target,
        tol: float,
        iterations: int = SERIAL_ITERATIONS,
        patient: bool = False,
        ball=None,
    ):
        """Damped Gauss–Newton from ``q`` (all variables, a list; not changed):
        ``(q, largest error, converged, |error|²)``, all in plain floats (numpy's per-call
        cost would exceed the arithmetic at this size).
        A start that stalls is given up early unless ``patient`` (which goes on to the
        least-squares minimum: the closest miss of a target out of reach); with ``ball``
        (``(centre, radius, known solution)``), so is one whose iterate leaves that ball or
        settles at the known solution or no nearer (the search for a nearer solution:
        ``_outside``)."""
        rows = 3 if target[3] is None else 6
        fast, error = self.fast, self._error
        q = list(q)
        p, R, cols = fast(q)
        e = error(p, R, target)
        cost = sum([v * v for v in e])
        err = max(map(abs, e))
        mu, checkpoint, gram = SERIAL_MU, err, None
        for it in range(iterations):
            if err < tol:
                self.last_columns = cols
                return q, err, True, cost
            if it and not it % STALL_EVERY and not patient:  # a minimum, not a solution
                if err > STALL * checkpoint:
                    break
                checkpoint = err
            if ball is not None and self._outside(ball, q, err):
                break
            if gram is None:
                gram = _SMALL[rows][0](cols)
            trial = self._step(q, cols, gram, e, mu * cost + self.floor, rows)
            if trial is None:
                break
            p, R, cols_new = fast(trial)
            e_new = error(p, R, target)
            cost_new = sum([v * v for v in e_new])
            if cost_new < cost:
                q, cols, e, cost, gram = trial, cols_new, e_new, cost_new, None
                err = max(map(abs, e))
                mu = max(mu * 0.3, 1e-3)
            else:
                mu *= 10.0
                if mu > 1e8:  # no step lowers the error: a local minimum or a limit
                    break
        self.last_columns = cols
        return q, err, err < tol, cost

    def _outside(self, ball, q: list[float], err: float) -> bool:
        """Whether a descent searching for a solution nearer ``ball[0]`` than the one known,
        ``ball[2]`` (``ball[1] / BALL`` from it), is heading elsewhere: its iterate outside
        the ball ``(ball[0], ball[1])``, or nearly converged (error below ``SETTLED``: what
        is left of its way is of the error's size, far less than ``SETTLED_GAP``) at the
        known solution or at one no nearer."""
        centre, radius, known = ball
        if self.distance(centre, q) > radius:
            return True
        if err >= SETTLED:
            return False
        y = self.wrap(q, centre)
        if self.distance(known, y) < SETTLED_GAP:
            return True
        return self.distance(centre, y) > radius / BALL + SETTLED_GAP

    def _step(self, q: list[float], cols, gram, e: list[float], lam: float, rows: int):
        """``q`` after one damped step ``Δq = Jᵀ (J Jᵀ + λ I)⁻¹ e`` (at most
        ``SERIAL_MAX_STEP`` per joint: the linearisation holds no further), ending at the
        joint limits; None where the step is not finite (``gram``: ``J Jᵀ`` of ``cols``)."""
        step = _SMALL[rows][1](gram, cols, e, lam)
        biggest = max(map(abs, step))
        if not biggest <= self.longest:
            if not math.isfinite(biggest):
                return None
            f = self.longest / biggest
            step = [v * f for v in step]
        trial = list(q)
        out = False
        for j, d, b in zip(self.joints, step, self._bounded):
            v = q[j] + d
            if b is not None and not b[0] <= v <= b[1]:
                out = True
            trial[j] = v
        if out:  # the step ends at a limit; the rest re-solved
            for j, v in zip(self.joints, self._at_limits(cols, gram, e, q, step, lam, rows)):
                trial[j] = v
        return trial

    def _at_limits(self, cols, gram, e, q, step, lam, rows) -> list[float]:
        """The joint values of a step that would take joints past their limits: those go to
        the limit, and the others are solved again for what is left of the error (so a
        joint at its limit does not stall the rest), until no more joints leave their
        range."""
        qj = [q[j] for j in self.joints]
        held = [False] * self.n
        fixed = [0.0] * self.n  # the held joints' step (to their limit)
        new = [a + d for a, d in zip(qj, step)]
        for _ in range(self.n):
            if not self._hold(new, qj, held, fixed):
                break
            free = self._free_step(cols, gram, e, held, fixed, lam, rows)
            if not all(map(math.isfinite, free)):
                break
            free.reverse()  # popped from the end: the free joints' steps in order
            new = [a + (f if h else free.pop()) for a, h, f in zip(qj, held, fixed)]
        # (clipped: a held joint's ``q + (limit - q)`` may round past its limit)
        return [min(max(v, b[0]), b[1]) if b else v for v, b in zip(new, self._bounded)]

    def _hold(self, new, qj, held, fixed) -> bool:
        """Hold the joints ``new`` takes past their limits (``held``, ``fixed``: their step
        to the limit, both updated); whether there were any not held yet."""
        more = False
        for k, b in enumerate(self._bounded):
            if held[k] or b is None or b[0] <= new[k] <= b[1]:
                continue
            held[k], more = True, True
            fixed[k] = min(max(new[k], b[0]), b[1]) - qj[k]
        return more

    @staticmethod
    def _free_step(cols, gram, e, held, fixed, lam, rows) -> list[float]:
        """The damped step of the joints not ``held`` for the error the held joints' steps
        ``fixed`` leave; ``J Jᵀ`` of the free columns is the held columns' share taken from
        the whole ``gram``."""
        make, solve = _SMALL[rows]
        left = list(e[:rows])
        for c, h, f in zip(cols, held, fixed):
            if h:
                for i in range(rows):
                    left[i] -= c[1 + i] * f
        rest = [a - b for a, b in zip(gram, make([c for c, h in zip(cols, held) if h]))]
        return solve(rest, [c for c, h in zip(cols, held) if not h], left, lam)

    # ---- distances and wrapping
    def wrap(self, q: list[float], near: list[float]) -> list[float]:
        """``q`` with every full-turn joint moved by whole turns to its value inside the
        limits nearest ``near`` (the solution's other joints unchanged)."""
        q = list(q)
        for k, j in enumerate(self.joints):
            if self.turns[k]:
                v = near[j] + math.remainder(q[j] - near[j], TWO_PI)
                if v > self.hi[k]:
                    v -= TWO_PI
                elif v < self.lo[k]:
                    v += TWO_PI
                q[j] = min(max(v, self.lo[k]), self.hi[k])
        return q

    def distance(self, a: list[float], b: list[float]) -> float:
        """Joint-space distance from ``a`` to ``b`` (travel; the short way only across the
        ends of a range of exactly one turn)."""
        total = 0.0
        for k, j in enumerate(self.joints):
            d = b[j] - a[j]
            if self.short[k]:
                d = math.remainder(d, TWO_PI)
            total += d * d
        return math.sqrt(total)

    # ---- the solution nearest the start
    def _table(self):
        """Sample configurations (Halton, over the joint ranges) and their end-effector
        poses, made on first use: starts whose pose is already near a target."""
        if self._samples is None:
            kin = self.kin
            X = np.repeat(((kin.lo + kin.hi) * 0.5)[None], TABLE_SIZE, axis=0)
            X[:, ~np.isfinite(X[0])] = 0.0
            span = np.where(
                kin.periodic[self.joints], TWO_PI, kin.hi[self.joints] - kin.lo[self.joints]
            )
            base = np.where(kin.periodic[self.joints], -math.pi, kin.lo[self.joints])
            X[:, self.joints] = base + _halton(TABLE_SIZE, self.n) * span
            T = kin.frames[kin.ee].evaluate(X, jacobian=False)[0]
            P, R = T[:, :3, 3], T[:, :3, :3].reshape(-1, 9)
            # Scores are one product: |p - t|² + w²·(3 - R:Rt) = c - [p, R]·[2t, w²·Rt]
            # with c = |p|² + |t|² + 3w² (the rows' |p|² kept here).
            self._samples = (
                np.ascontiguousarray(X[:, self.joints]),
                np.ascontiguousarray(np.concatenate([P, R], axis=1)),
                np.einsum("ij,ij->i", P, P),
            )
        return self._samples

    def _starts(self, target: np.ndarray, count: int, near=None, radius: float = 0.0, avoid=()):
        """The ``count`` samples whose poses are nearest ``target`` (position, plus the
        turn between the orientations weighed by the reach squared), nearest first, none
        within ``AVOID`` of one taken before it (it would most likely fall into the same
        basin); with ``near`` (joint values), only samples less than ``radius`` from it, and
        none within ``AVOID`` of the solutions in ``avoid`` (their basins are known)."""
        Q, F, P2 = self._table()
        # |p - t|², plus for a pose (3 - trace(Rtᵀ R))·reach²: 4 sin²(θ/2) ≈ θ² for the
        # angle θ between the orientations
        t = target if target.shape == (3,) else target[:3, 3]
        if target.shape == (3,):
            score = P2 - F[:, :3] @ (2.0 * t)
        else:
            w2 = self.reach**2
            score = P2 - F @ np.concatenate([2.0 * t, w2 * target[:3, :3].ravel()])
            score += 3.0 * w2
        score += float(t @ t)
        if near is not None:
            D = Q - near
            if self._turns.any():  # full-turn joints: each sample's value nearest ``near``
                turns = D[:, self._turns]
                turns -= TWO_PI * np.rint(turns * (1.0 / TWO_PI))
                D[:, self._turns] = turns
                Q = D + near
            score[np.einsum("ij,ij->i", D, D) >= radius * radius] = np.inf
        pool = min(SPREAD * count, len(score) - 1)
        best = np.argpartition(score, pool)[:pool]
        best = best[np.argsort(score[best])]
        best = best[np.isfinite(score[best])]
        return _spread(Q[best], count, list(avoid))

    def solve(self, x0: np.ndarray, target: np.ndarray, restarts: int = 30):
        """``(x, err, ok)``: the solution nearest ``x0`` found (see the module docstring);
        on failure the start that came closest, with its largest error."""
        kin = self.kin
        tol = kin.tol
        t = self.target(target)
        start = x0.tolist()
        q, err, ok, cost = self.descend(start, t, tol)
        best_miss = (cost, q)
        if not ok and restarts > 0:
            q, ok, best_miss = self._restart(start, target, t, restarts, best_miss)
        if not ok:  # the best start, taken on to its least-squares minimum
            q, err, _, _ = self.descend(best_miss[1], t, tol, iterations=200, patient=True)
            x = np.array(self.wrap(q, start))
            return x, kin.miss(x, target, err), False
        found = self.wrap(q, start)
        if restarts > 0:
            found = self.nearer(start, found, target, t, tol)
        p, R, _ = self.fast(found)
        err = max(abs(v) for v in self._error(p, R, t))
        return np.array(found), err, err < tol * 10

    def _restart(self, start, target, t, restarts, best_miss):
        """``(q, converged, best miss)`` of the first start that converges: the table's
        samples whose poses are nearest the target (spread out), then Halton seeds (at
        least all of those: an arm's basins are many, and cheap to try)."""
        table = self._starts(target, TABLE_STARTS)
        for k in range(max(restarts, len(table) + len(self.seeds))):
            seed = table[k] if k < len(table) else self.seeds[(k - len(table)) % len(self.seeds)]
            q, _, ok, cost = self.descend(self._full(start, seed), t, self.kin.tol)
            if ok:
                return q, True, best_miss
            if cost < best_miss[0]:
                best_miss = (cost, q)
        return best_miss[1], False, best_miss

    def nearer(self, start, q, target, t, tol):
        """``q`` or a nearer solution (module docstring): from the start mirrored away from
        ``q`` and from the table's samples inside the ball about the start that ``q``
        bounds, nearest the target's pose first; then, for a redundant arm, along its
        self-motion."""
        gap = self.distance(start, q)
        if gap <= NEAR:  # small moves, the everyday case, pay nothing
            return q
        rows = 3 if t[3] is None else 6
        starts = [[2.0 * start[j] - q[j] for j in self.joints]]  # the start mirrored
        # Far more joints than the task needs (a point for six joints): the minimum-norm
        # steps from the start already end near it, and the self-motion slide does the rest.
        if self.n <= rows + 1:
            x0 = np.array([start[j] for j in self.joints])
            starts += self._starts(target, NEAR_STARTS, x0, gap, [np.array(q)[self.joints]])
        q, gap = self._nearest_of(start, starts, q, gap, t, tol)
        if self.n > rows:
            q, gap = self._slide(start, q, gap, t, tol, rows)
        return q

    def _nearest_of(self, start, starts, q, gap, t, tol):
        """The nearest to ``start`` of ``q`` (``gap`` from it) and the solutions the
        descents from ``starts`` reach: ``(q, gap)``."""
        for seed in starts:
            ball = (start, gap * BALL, q)
            y, _, ok, _ = self.descend(self._full(start, seed), t, tol, ball=ball)
            if not ok:
                continue
            y = self.wrap(y, start)
            d = self.distance(start, y)
            if d < gap - 1e-9:
                q, gap = y, d
        return q, gap

    def _full(self, start: list[float], values) -> list[float]:
        """``start`` with the joints set to ``values`` (those with limits kept inside)."""
        s = list(start)
        for i, j in enumerate(self.joints):
            v = float(values[i])
            s[j] = v if self.turns[i] else min(max(v, self.lo[i]), self.hi[i])
        return s

    def _slide(self, start, q, gap, t, tol, rows):
        """A redundant arm's solution moved along its self-motion towards ``start``: the
        difference projected on the Jacobian's null space (the whole of it, else a half or
        a quarter: the self-motion is curved), polished back onto the target, kept while
        it comes nearer."""
        make, solve = _SMALL[rows]
        cols = self.fast(q)[2]
        for _ in range(NEAR_SLIDES):
            z = [start[j] - q[j] for j in self.joints]
            for k in range(self.n):
                if self.short[k]:
                    z[k] = math.remainder(z[k], TWO_PI)
            Jz = [sum([c[1 + i] * v for c, v in zip(cols, z)]) for i in range(rows)]
            dz = [a - b for a, b in zip(z, solve(make(cols), cols, Jz, self.floor))]
            for share in (1.0, 0.5, 0.25):
                trial = list(q)
                for k, j in enumerate(self.joints):
                    v = q[j] + share * dz[k]
                    if not self.turns[k]:
                        v = min(max(v, self.lo[k]), self.hi[k])
                    trial[j] = v
                y, _, ok, _ = self.descend(trial, t, tol, iterations=10)
                if ok:
                    y = self.wrap(y, start)
                    d = self.distance(start, y)
                    if d < gap - 1e-6:
                        q, gap, cols = y, d, self.last_columns
                        break
            else:
                break  # no share of the slide comes nearer: a nearest point of the motion
        return q, gap
