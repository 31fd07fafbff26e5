"""Human-readable equations: a frame as ``Anchor · Rz(R0.yaw) · T(1, 0, 0) · ...``."""

from __future__ import annotations

from ..ir import Op
from .build import ClosureDef, FrameDef

AXES = "xyz"


def _num(v: float) -> str:
    return f"{v:.6g}"


def describe_op(op: Op, statics: dict[str, float]) -> str:
    if op.param is None or op.param in statics:
        value = op.value(statics[op.param], statics) if op.param else op.const
        if value == 0.0:
            return ""
        arg = _num(value)
    else:
        coeff = op.coefficient(statics)
        scale = "" if coeff == 1 else ("-" if coeff == -1 else f"{_num(coeff)}*")
        arg = f"{scale}{op.param}" + (f" + {_num(op.const)}" if op.const else "")
    if op.kind == "rot":
        return f"R{AXES[op.axis]}({arg})"
    vec = ["0", "0", "0"]
    vec[op.axis] = arg
    return f"T({', '.join(vec)})"


def describe_frame(frame: FrameDef, statics: dict[str, float]) -> str:
    p = frame.base[:3, 3]
    parts = [f"Anchor({_num(p[0])}, {_num(p[1])}, {_num(p[2])})"]
    parts += [s for s in (describe_op(op, statics) for op in frame.ops) if s]
    return f"{frame.name} = " + " · ".join(parts)


def describe_closure(c: ClosureDef, frames: list[FrameDef]) -> str:
    what = {
        "pose": "pose",
        "position": "position",
        "position+axis": f"position and {AXES[c.axis]} axis",
    }
    return f"at {c.vertex}: {frames[c.a].name} and {frames[c.b].name} agree in {what[c.kind]}"
