"""Straight-line code of the model's frames for the generated controller, without sympy.

Each frame is a product of constant 4x4 matrices and joint motions (``runtime["frames"]``:
``consts`` and ``ops``).  Its entries are kept as *linear forms*: sums of float-weighted
products of named intermediates (``{(name, ...): weight}``, the empty product being the
constant).  After every motion each entry that is not a single name or a constant becomes
a new named intermediate, so the code stays a DAG of small products (as the sympy version
in ``model/symbolic.py`` built it) -- but without sympy's import (~0.8 s) and its
``expand``/``cse`` (~1 s a robot).  Identical right-hand sides share one name, ``cos(-q)``
is ``cos(q)``, and the Jacobian's ``p - o`` differences are named once.

Output: ``name(q) -> (p, R, columns)`` -- position (3), rotation (9, row major) and
Jacobian columns ``((variable, vx, vy, vz, wx, wy, wz), ...)``: the same function the
controller's runtime calls (``FRAME_FUNCTIONS``), plain Python with ``math``.
"""

from __future__ import annotations

import numpy as np

ROT, TRANS = 0, 1
WIDTH = 100  # the generated module's line length (ruff format)
LONG_ENTRY = 60  # Jacobian entries longer than this get a name (a tuple line each)

Form = dict  # {monomial (tuple of names): weight}; () is the constant term


def _exact(v: float) -> float:
    """``v`` with rounding noise around 0 and ±1 removed (as the constant matrices carry)."""
    for exact in (0.0, 1.0, -1.0):
        if abs(v - exact) < 1e-15:
            return exact
    return float(v)


def _const(v: float) -> Form:
    v = _exact(v)
    return {(): v} if v else {}


def _sym(name: str, weight: float = 1.0) -> Form:
    return {(name,): weight}


def _add(f: Form, g: Form, k: float = 1.0) -> Form:
    """``f + k g`` (terms that cancel exactly are dropped)."""
    out = dict(f)
    for m, w in g.items():
        total = out.get(m, 0.0) + k * w
        if total:
            out[m] = total
        else:
            out.pop(m, None)
    return out


def _mul(f: Form, g: Form) -> Form:
    """``f g``, expanded."""
    out: Form = {}
    for m1, w1 in f.items():
        for m2, w2 in g.items():
            m = tuple(sorted(m1 + m2, key=_order))
            total = out.get(m, 0.0) + w1 * w2
            if total:
                out[m] = total
            else:
                out.pop(m, None)
    return out


def _order(name: str) -> tuple[str, int]:
    """Names in the order they were made (``t2`` before ``t10``)."""
    head = name.rstrip("0123456789")
    return head, int(name[len(head) :] or 0)


def _number(v: float) -> str:
    if v == int(v) and abs(v) <= 1:
        return str(int(v))
    return repr(float(v))


def _terms(f: Form) -> list[str]:
    """The printed terms of a form, each with its sign (``-0.4 * t1 * t2``, ``t3``, ``0.5``)."""
    out = []
    for m in sorted((m for m in f if m), key=lambda m: [_order(n) for n in m]):
        w = f[m]
        body = " * ".join(m)
        out.append(body if w == 1 else f"-{body}" if w == -1 else f"{_number(w)} * {body}")
    if () in f:
        out.append(_number(f[()]))
    return out


def _joined(terms: list[str]) -> str:
    if not terms:
        return "0"
    text = terms[0]
    for term in terms[1:]:
        text += f" - {term[1:]}" if term.startswith("-") else f" + {term}"
    return text


def text(f: Form) -> str:
    """Python source of a form."""
    return _joined(_terms(f))


def _atomic(f: Form) -> bool:
    """A constant, a name or a negated name: written in place, never given a name."""
    if len(f) == 0 or (len(f) == 1 and () in f):
        return True
    if len(f) != 1:
        return False
    ((m, w),) = f.items()
    return len(m) == 1 and w in (1.0, -1.0)


class _Code:
    """Straight-line assignments, one fresh name for every distinct right-hand side."""

    def __init__(self):
        self.lines: list[tuple[str, list[str]]] = []  # (name, printed terms)
        self.known: dict[str, str] = {}  # printed right-hand side -> its name
        self.count = {"t": 0, "c": 0}

    def name(self, f: Form, prefix: str = "t") -> Form:
        if _atomic(f):
            return f
        terms = _terms(f)
        rhs = _joined(terms)
        if rhs not in self.known:
            self.known[rhs] = f"{prefix}{self.count[prefix]}"
            self.count[prefix] += 1
            self.lines.append((self.known[rhs], terms))
        return _sym(self.known[rhs])

    def call(self, function: str, argument: str) -> Form:
        """A name for ``math.function(argument)``."""
        rhs = f"math.{function}({argument})"
        if rhs not in self.known:
            self.known[rhs] = f"t{self.count['t']}"
            self.count["t"] += 1
            self.lines.append((self.known[rhs], [rhs]))
        return _sym(self.known[rhs])


def _turn(code: _Code, var: int, coeff: float, offset: float) -> tuple[Form, Form]:
    """``cos`` and ``sin`` of ``coeff q + offset``, sharing ``cos(-x) = cos(x)``."""
    coeff, offset = _exact(coeff), _exact(offset)
    sign = 1.0
    if coeff < 0 or (coeff == 0 and offset < 0):
        coeff, offset, sign = -coeff, -offset, -1.0
    argument = text(_add(_sym(f"q_{var}", coeff) if coeff else {}, _const(offset)))
    c = code.call("cos", argument)
    s = code.call("sin", argument)
    return c, {m: sign * w for m, w in s.items()}


def _matrix(M) -> list[list[Form]]:
    return [[_const(v) for v in row] for row in np.asarray(M, dtype=float)[:3]]


def _times(T: list[list[Form]], M) -> list[list[Form]]:
    """``T M`` for a constant ``M`` (the last row of both is ``0 0 0 1``)."""
    M = np.asarray(M, dtype=float)
    out = []
    for row in T:
        new = []
        for j in range(4):
            entry = dict(row[3]) if j == 3 else {}  # M's last row is 0 0 0 1
            for m in range(3):
                weight = _exact(M[m][j])
                if weight:
                    entry = _add(entry, row[m], weight)
            new.append(entry)
        out.append(new)
    return out


def frame_equations(frame: dict) -> tuple[_Code, dict]:
    """The assignments and the outputs ``p`` (3), ``R`` (9, row major) and ``J``
    ({variable: 6 forms}) of one runtime frame."""
    code = _Code()
    T = _matrix(frame["consts"][0])
    records = []
    for k, (kind, axis, var, coeff, offset) in enumerate(frame["ops"]):
        column = [T[i][axis] for i in range(3)]
        if kind == ROT:
            records.append((ROT, var, coeff, column, [T[i][3] for i in range(3)]))
            _rotate(code, T, axis, _turn(code, var, coeff, offset))
        else:
            records.append((TRANS, var, coeff, column, None))
            _slide(T, axis, _add(_sym(f"q_{var}", _exact(coeff)) if coeff else {}, _const(offset)))
        T = [[code.name(e) for e in row] for row in _times(T, frame["consts"][k + 1])]
    return code, _outputs(code, T, records)


def _outputs(code: _Code, T: list[list[Form]], records: list) -> dict:
    p = [T[i][3] for i in range(3)]
    R = [T[i][j] for i in range(3) for j in range(3)]
    return {"p": p, "R": R, "J": _jacobian(code, records, p)}


def _slide(T: list[list[Form]], axis: int, value: Form) -> None:
    """``T`` times a slide of ``value`` along ``axis``, in place (the position column)."""
    for i in range(3):
        T[i][3] = _add(T[i][3], _mul(value, T[i][axis]))


def _rotate(code: _Code, T: list[list[Form]], axis: int, turn: tuple[Form, Form]) -> None:
    """``T`` times a turn about ``axis`` (its ``cos``, ``sin``), in place: the two columns
    it mixes, each entry named (expanded through the constant that follows, each entry
    would grow threefold a joint)."""
    c, s = turn
    a, b = (axis + 1) % 3, (axis + 2) % 3
    for i in range(3):
        ta, tb = T[i][a], T[i][b]
        T[i][a] = code.name(_add(_mul(c, ta), _mul(s, tb)))
        T[i][b] = code.name(_add(_mul(c, tb), _mul(s, ta), -1.0))


def _jacobian(code: _Code, records: list, p: list[Form]) -> dict[int, list[Form]]:
    """``{variable: 6 forms}``: each motion's column at the frame's origin ``p`` (a turn
    moves it by ``w × (p - origin)``), summed per variable."""
    J: dict[int, list[Form]] = {}
    for kind, var, coeff, w, origin in records:
        col = J.setdefault(var, [{} for _ in range(6)])
        cf = _exact(coeff)
        if kind == ROT:
            d = [code.name(_add(p[i], origin[i], -1.0), "c") for i in range(3)]
            lin = [
                _add(_mul(w[1], d[2]), _mul(w[2], d[1]), -1.0),
                _add(_mul(w[2], d[0]), _mul(w[0], d[2]), -1.0),
                _add(_mul(w[0], d[1]), _mul(w[1], d[0]), -1.0),
            ]
            for i in range(3):
                col[i] = _add(col[i], lin[i], cf)
                col[3 + i] = _add(col[3 + i], w[i], cf)
        else:
            for i in range(3):
                col[i] = _add(col[i], w[i], cf)
    for var, col in J.items():  # a long entry gets a name: one tuple line stays readable
        J[var] = [code.name(e, "c") if len(text(e)) > LONG_ENTRY else e for e in col]
    return J


def _live(code: _Code, outputs: list[str]) -> list[tuple[str, list[str]]]:
    """The assignments the outputs need (an intermediate left unused is dropped)."""
    import re

    word = re.compile(r"[A-Za-z_]\w*")
    needed = {n for out in outputs for n in word.findall(out)}
    kept = []
    for name, terms in reversed(code.lines):
        if name in needed:
            kept.append((name, terms))
            needed.update(n for t in terms for n in word.findall(t))
    kept.reverse()
    return kept


def _assignment(name: str, terms: list[str]) -> list[str]:
    """``    name = a + b`` or, too long for a line, one term a line in parentheses (as
    ``ruff format`` breaks it)."""
    line = f"    {name} = {_joined(terms)}"
    if len(line) <= WIDTH or len(terms) < 2:
        return [line]
    body = [f"        {terms[0]}"]
    body += [f"        - {t[1:]}" if t.startswith("-") else f"        + {t}" for t in terms[1:]]
    return [f"    {name} = (", *body, "    )"]


def frame_function(frame: dict, n: int, name: str) -> str:
    """Python source of ``name(q) -> (p, R, columns)``: the frame's position (3), rotation
    (9, row major) and Jacobian columns ``((variable, vx, vy, vz, wx, wy, wz), ...)``."""
    code, out = frame_equations(frame)
    variables = sorted(out["J"])
    p = [text(f) for f in out["p"]]
    R = [text(f) for f in out["R"]]
    J = [[text(f) for f in out["J"][v]] for v in variables]
    outputs = p + R + [e for col in J for e in col]
    kept = _live(code, outputs)
    lines = [
        f"def {name}(q):",
        f'    """{frame["name"]}: pose and Jacobian (straight-line code)."""',
    ]
    lines += [f"    q_{i} = q[{i}]" for i in _inputs(kept, outputs) if i < n]
    for target, terms in kept:
        lines += _assignment(target, terms)
    return "\n".join(lines + _returned(p, R, variables, J)) + "\n"


def _returned(p: list[str], R: list[str], variables: list[int], J: list[list[str]]) -> list[str]:
    """The ``return ((p), (R), ((variable, column), ...))`` lines."""
    lines = [
        "    return (",
        f"        ({', '.join(p)}),",
        f"        ({', '.join(R)}),",
        "        (",
    ]
    lines += [f"            ({v}, {', '.join(col)})," for v, col in zip(variables, J)]
    return [*lines, "        ),", "    )"]


def _inputs(kept: list, outputs: list[str]) -> list[int]:
    """The joint inputs (``q_3``) the function reads, in order."""
    import re

    found = re.compile(r"\bq_(\d+)\b")
    words = {w for out in outputs for w in found.findall(out)}
    words |= {w for _, terms in kept for t in terms for w in found.findall(t)}
    return sorted(int(w) for w in words)


def frame_functions(runtime: dict) -> tuple[str, list[str]]:
    """Source of every frame's function, and their names in frame order."""
    n = len(runtime["variables"])
    names, parts = [], []
    for k, frame in enumerate(runtime["frames"]):
        name = f"_frame_{k}"
        parts.append(frame_function(frame, n, name))
        names.append(name)
    return "\n\n".join(parts), names


def compiled(model: dict) -> tuple:
    """The frames' straight-line functions for ``Kinematics(model, fast_frames)``, which
    calls them for one configuration: the compiler's own solves (home, the analysis) then
    run the code the controller runs instead of the general product of motions (~50x
    slower a call).  Generated and compiled at the first call (a robot nothing solves one
    configuration at a time for, a 1,000-joint chain's check, never pays for it)."""
    holder = _Compiled(model)
    return tuple(_Lazy(holder, k) for k in range(len(model["frames"])))


class _Compiled:
    """Every frame's function of one model, made once, when first asked for."""

    def __init__(self, model: dict):
        self.model, self.functions = model, None

    def get(self, k: int):
        if self.functions is None:
            import math

            code, names = frame_functions(self.model)
            scope: dict = {"math": math}
            exec(compile(code, "<mperl frames>", "exec"), scope)  # our own generated code
            self.functions = [scope[name] for name in names]
        return self.functions[k]


class _Lazy:
    """Frame ``k``'s function, compiled at its first call."""

    def __init__(self, holder: _Compiled, k: int):
        self.holder, self.k, self.function = holder, k, None

    def __call__(self, q):
        if self.function is None:
            self.function = self.holder.get(self.k)
        return self.function(q)
