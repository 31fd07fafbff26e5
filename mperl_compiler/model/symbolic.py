"""Symbolic kinematics (sympy): the reference for the straight-line frame code.

The generated controller's frame code now comes from ``model/straight.py`` (the same DAG
without sympy's import and ``expand``/``cse``, for compile time); this module builds it
with sympy and the tests hold the two to each other and to the product of motions.

Each frame of the model is built as a sympy expression of its joint variables, one joint
motion at a time: after every motion the frame's entries become named intermediates, so the
expressions stay a DAG of small products instead of trees that grow threefold per joint.
The outputs -- position, rotation and the geometric Jacobian (``ω`` and ``ω × (p - o)`` of
every rotation, the axis of every slide) -- then go through ``sympy.cse`` and are printed as
plain Python with ``math``: no sympy, no loops and no matrix products at run time.

Also used for ``TransformationMatrix`` printouts: :func:`frame_matrix` gives the symbolic
4x4 of a frame with the parameters' own names.
"""

from __future__ import annotations

import keyword
import re

import numpy as np

ROT, TRANS = 0, 1


def _exact(v: float):
    import sympy as sp

    for exact in (0, 1, -1):
        if abs(v - exact) < 1e-15:
            return sp.Integer(exact)
    return sp.Float(repr(float(v)), 17)


def _matrix(M) -> list[list]:
    return [[_exact(v) for v in row] for row in np.asarray(M, dtype=float)]


class _Builder:
    """Straight-line assignments, with a fresh name for every non-trivial intermediate."""

    def __init__(self, prefix: str):
        self.prefix = prefix
        self.assignments: list[tuple[object, object]] = []

    def name(self, expr):
        import sympy as sp

        if expr.is_Atom or (
            expr.is_Mul and len(expr.args) == 2 and expr.args[0] == -1 and expr.args[1].is_Atom
        ):
            return expr
        symbol = sp.Symbol(f"{self.prefix}{len(self.assignments)}")
        self.assignments.append((symbol, expr))
        return symbol


def frame_equations(frame: dict, variable_symbols) -> tuple[list, dict]:
    """``(assignments, outputs)`` of one runtime frame: outputs ``p`` (3), ``R`` (3x3, row
    major) and ``J`` ({variable: 6 entries}) in terms of the assignments' symbols."""
    import sympy as sp

    b = _Builder("t")
    T = _matrix(frame["consts"][0])
    records = []
    for k, (kind, axis, var, coeff, offset) in enumerate(frame["ops"]):
        value = _exact(coeff) * variable_symbols[var] + _exact(offset)
        column = [T[i][axis] for i in range(3)]
        if kind == ROT:
            records.append((ROT, var, coeff, column, [T[i][3] for i in range(3)]))
            c, s = b.name(sp.cos(value)), b.name(sp.sin(value))
            a, bb = (axis + 1) % 3, (axis + 2) % 3
            for i in range(3):
                # Named before the constant that follows multiplies them: expanded
                # through a dense constant, each entry would grow threefold.
                ta, tb = T[i][a], T[i][bb]
                T[i][a] = b.name(sp.expand(c * ta + s * tb))
                T[i][bb] = b.name(sp.expand(c * tb - s * ta))
        else:
            records.append((TRANS, var, coeff, column, None))
            for i in range(3):
                T[i][3] = T[i][3] + value * T[i][axis]
        M = _matrix(frame["consts"][k + 1])
        T = [
            [sum((T[i][m] * M[m][j] for m in range(4)), sp.Integer(0)) for j in range(4)]
            for i in range(3)
        ]
        T.append([sp.Integer(0)] * 3 + [sp.Integer(1)])
        T = [
            [b.name(sp.expand(e)) if i < 3 else e for j, e in enumerate(row)]
            for i, row in enumerate(T)
        ]
    p = [T[i][3] for i in range(3)]
    R = [T[i][j] for i in range(3) for j in range(3)]
    return b.assignments, {"p": p, "R": R, "J": _jacobian(records, p)}


def _jacobian(records: list, p: list) -> dict[int, list]:
    """``{variable: 6 entries}``: each motion's column at the frame's origin ``p`` (a turn
    moves it by ``w × (p - origin)``), summed per variable."""
    import sympy as sp

    J: dict[int, list] = {}
    for kind, var, coeff, w, origin in records:
        col = J.setdefault(var, [sp.Integer(0)] * 6)
        cf = _exact(coeff)
        if kind == ROT:
            d = [p[i] - origin[i] for i in range(3)]
            lin = [w[1] * d[2] - w[2] * d[1], w[2] * d[0] - w[0] * d[2], w[0] * d[1] - w[1] * d[0]]
            for i in range(3):
                col[i] += cf * lin[i]
                col[3 + i] += cf * w[i]
        else:
            for i in range(3):
                col[i] += cf * w[i]
    return J


def frame_function(frame: dict, n: int, name: str) -> str:
    """Python source of ``name(q) -> (p, R, columns)``: the frame's position (3), rotation
    (9, row major) and Jacobian columns ``((variable, vx, vy, vz, wx, wy, wz), ...)``."""
    import sympy as sp
    from sympy.printing.pycode import PythonCodePrinter

    q = [sp.Symbol(f"q_{i}") for i in range(n)]
    assignments, out = frame_equations(frame, q)
    variables = sorted(out["J"])
    flat = out["p"] + out["R"] + [e for v in variables for e in out["J"][v]]
    # The joint-by-joint intermediates come first; cse then shares what the outputs have in
    # common (the Jacobian's ``p - o`` differences and their products).
    replacements, rest = sp.cse(flat, symbols=sp.numbered_symbols("c"), optimizations=None)
    printer = PythonCodePrinter({"standard": "python3", "fully_qualified_modules": True})
    lines = [
        f"def {name}(q):",
        f'    """{frame["name"]}: pose and Jacobian (straight-line code)."""',
    ]
    exprs = [e for _, e in assignments] + flat
    used = {int(s.name[2:]) for e in exprs for s in e.free_symbols if s.name.startswith("q_")}
    for i in sorted(used):
        lines.append(f"    q_{i} = q[{i}]")
    for symbol, expr in assignments:
        lines.append(f"    {symbol} = {printer.doprint(expr)}")
    for symbol, expr in replacements:
        lines.append(f"    {symbol} = {printer.doprint(expr)}")
    p, R, J = rest[:3], rest[3:12], rest[12:]

    def tup(values) -> str:
        return "(" + ", ".join(printer.doprint(v) for v in values) + ")"

    lines.append("    return (")
    lines.append(f"        {tup(p)},")
    lines.append(f"        {tup(R)},")
    lines.append("        (")
    for i, v in enumerate(variables):
        lines.append(
            f"            ({v}, "
            + ", ".join(printer.doprint(e) for e in J[6 * i : 6 * i + 6])
            + "),"
        )
    lines.append("        ),")
    lines.append("    )")
    return _normalise("\n".join(lines)) + "\n"


def _normalise(source: str) -> str:
    """Spacing as a formatter would put it (``a * b``, ``x**2``), statement by statement."""
    import ast

    out = []
    for line in source.splitlines():
        stripped = line.strip()
        if (
            "=" in stripped
            and not stripped.startswith(("def ", '"""', "return"))
            and stripped[0] != "("
        ):
            indent = line[: len(line) - len(line.lstrip())]
            line = indent + ast.unparse(ast.parse(stripped))
        elif stripped.startswith("(") or stripped.startswith("return"):
            pass
        out.append(line)
    text = "\n".join(out)
    text = re.sub(r"(?<=\w) \*\* (?=\w)", "**", text)
    text = re.sub(r"(?<=\w)\*(?=[\w(])", " * ", text)
    return "\n".join(_split_long(line) for line in text.splitlines())


def _split_long(line: str, width: int = 100) -> str:
    """``name = a + b - c`` too long for one line, as a formatter breaks it: in parentheses,
    one term a line, each starting with its operator."""
    match = re.match(r"^(\s*)(\w+) = (.*)$", line)
    if len(line) <= width or not match:
        return line
    indent, name, expr = match.groups()
    terms, depth, start = [], 0, 0
    for i, ch in enumerate(expr):
        depth += ch in "(["
        depth -= ch in ")]"
        if depth == 0 and i > 0 and expr[i - 1 : i + 2] in (" + ", " - "):
            terms.append(expr[start : i - 1])
            start = i
    terms.append(expr[start:])
    inner = indent + "    "
    body = "\n".join(inner + t for t in terms)
    return f"{indent}{name} = (\n{body}\n{indent})"


def _symbol_name(param: str) -> str:
    out = re.sub(r"\W", "_", param)
    return out + "_" if keyword.iskeyword(out) else out


def frame_matrix(frame: dict, names: list[str]):
    """The symbolic 4x4 of a runtime frame, in the parameters' own names (for printing)."""
    import sympy as sp

    symbols = [sp.Symbol(n) for n in names]
    T = sp.Matrix(_matrix(frame["consts"][0]))
    for k, (kind, axis, var, coeff, offset) in enumerate(frame["ops"]):
        value = _exact(coeff) * symbols[var] + _exact(offset)
        M = sp.eye(4)
        if kind == TRANS:
            M[axis, 3] = value
        else:
            a, b = (axis + 1) % 3, (axis + 2) % 3
            M[a, a], M[a, b], M[b, a], M[b, b] = (
                sp.cos(value),
                -sp.sin(value),
                sp.sin(value),
                sp.cos(value),
            )
        T = T * M * sp.Matrix(_matrix(frame["consts"][k + 1]))
    return sp.simplify(T)
