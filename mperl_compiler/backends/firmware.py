"""The firmware backend: one C header describing every bus node of a robot, and the C side of
the hardware table.

``emit_firmware`` turns a list of :class:`NodeSpec` (one per actuated or sensed parameter, in
source order) into ``firmware/<module>_nodes.h``, which the node firmware in ``firmware/``
includes: addresses, node kinds, limits and home in the node's integer micro-units, and the
step (or count) scale.  The wire protocol the nodes speak is ``docs/protocol.md``.

``hardware_header`` renders the hardware table (``runtime/hardware.py``: micro-units, bus
addresses, the step clock, the node kind and unit enums) as ``firmware/src/mperl_hardware.h``,
which the firmware's own headers read instead of writing the numbers again; ``python -m
mperl_compiler.backends.firmware`` rewrites it (a test checks the checked-in copy is current).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import PurePath

import jinja2

from ..frontend.escape import c_comment, c_string_body
from ..resources import VERSION, data_text
from ..runtime import hardware
from ..runtime.hardware import KIND_UNITS, MICRO  # the node kinds and units: the one table
from ..runtime.hardware import MAX_NODE as MAX_ADDRESS

INT32_MAX = 2**31 - 1
STEPPER_MAX_SPEED = hardware.STEPPER_MAX_SPEED  # steps/s: one step per two ticks
STEPPER_MAX_ACCEL = 200_000  # steps/s^2: keeps the planner's integer arithmetic in range
HARDWARE_HEADER = "firmware/src/mperl_hardware.h"  # in the repository, from hardware_header()


def kind_enum(kind: str) -> str:
    """The C enumerator of a node kind (``mperl_kind_t``): ``MPERL_KIND_ROTARY_STEPPER``."""
    return f"MPERL_KIND_{kind.upper()}"


def unit_enum(unit: str) -> str:
    """The C enumerator of a unit (``mperl_unit_t``): ``MPERL_UNIT_RAD``."""
    return f"MPERL_UNIT_{unit.upper()}"


KIND_ENUMS = {kind: kind_enum(kind) for kind in hardware.KIND_CODES}
STEPPERS = hardware.STEPPER_KINDS

# Default motion limits in SI units (per second, per second squared).
DEFAULT_SPEED = {"rotary_stepper": 1.0, "linear_stepper": 0.01, "spool": 0.05}
DEFAULT_ACCEL = {"rotary_stepper": 4.0, "linear_stepper": 0.05, "spool": 0.2}


@dataclass(frozen=True)
class NodeSpec:
    """One bus node: an actuated or sensed parameter and the hardware behind it."""

    name: str  # parameter name, e.g. "R0.yaw", "Arm2.R0.yaw", "S0.bend_pitch"
    address: int  # bus address, 1..N in source order
    kind: str  # one of KIND_UNITS
    unit: str  # "rad" | "m"
    lo: float
    hi: float
    home: float  # joint limits and home value in SI units
    steps_per_unit: float  # motor steps per rad / per m (sensor counts per unit for sensors)
    max_speed: float | None = None  # SI units/s; None: the kind's default
    max_accel: float | None = None  # SI units/s^2; None: the kind's default
    endstop: bool = True  # steppers: home against a lower-limit switch


def default_steps_per_unit(kind: str, motor: str = "nema17") -> float:
    """Steps (or counts) per SI unit for the stock hardware of ``kind``.

    Steppers use ``motor`` ("nema17": 3200 microsteps/rev, "28byj48": 4096 half-steps/rev)
    directly on a rotary joint, on an 8 mm lead screw for a linear one, or on a 15 mm spool
    for a cable.  Encoders are potentiometers on a 10-bit ADC (270 degrees, or 100 mm);
    a load cell's scale is a placeholder to calibrate.
    """
    return hardware.steps_per_unit(kind, motor if kind in STEPPERS else None)


def c_identifier(name: str) -> str:
    """``Arm2.R0.yaw`` -> ``ARM2_R0_YAW``."""
    ident = re.sub(r"[^A-Za-z0-9_]", "_", name).upper()
    return ident if not ident[:1].isdigit() else "_" + ident


def _micro(value: float, what: str) -> int:
    micro = round(value * MICRO)
    if not math.isfinite(value) or abs(micro) > INT32_MAX:
        raise ValueError(f"{what} = {value!r} does not fit the node's 32-bit micro-units")
    return micro


def _c_float(x: float) -> str:
    text = f"{x:.9g}"
    if not any(c in text for c in ".en"):
        text += ".0"
    return text + "f"


def _steps_per_second(value: float | None, default: float, spu: float, most: int) -> int:
    si = default if value is None else value
    if not (math.isfinite(si) and si > 0):
        raise ValueError(f"motion limit {si!r} must be a positive number")
    return max(1, min(most, round(si * spu)))


def _check_node(node: NodeSpec, what: str) -> None:
    """ValueError unless the node's kind, unit, address and steps per unit are valid."""
    if node.kind not in KIND_UNITS:
        raise ValueError(f"{what}: unknown kind {node.kind!r} (kinds: {', '.join(KIND_UNITS)})")
    if node.unit != KIND_UNITS[node.kind]:
        raise ValueError(
            f"{what}: a {node.kind} node measures {KIND_UNITS[node.kind]}, not {node.unit}"
        )
    if not 1 <= node.address <= MAX_ADDRESS:
        raise ValueError(f"{what}: address {node.address} is outside 1..{MAX_ADDRESS}")
    if not (math.isfinite(node.steps_per_unit) and node.steps_per_unit > 0):
        raise ValueError(f"{what}: steps_per_unit must be positive, got {node.steps_per_unit!r}")


def _entry(node: NodeSpec) -> dict[str, object]:
    """The header template's data of one node (its limits checked)."""
    what = f"node {node.name!r}"
    _check_node(node, what)
    lo, hi, home = (
        _micro(v, f"{node.name}.{k}")
        for k, v in (("lo", node.lo), ("hi", node.hi), ("home", node.home))
    )
    if not lo < hi:
        raise ValueError(f"{what}: lower limit {node.lo} is not below upper limit {node.hi}")
    if not lo <= home <= hi:
        raise ValueError(f"{what}: home {node.home} is outside [{node.lo}, {node.hi}]")
    stepper = node.kind in STEPPERS
    spu = node.steps_per_unit
    return {
        "name": c_string_body(node.name),
        "comment": c_comment(node.name),
        "macro": c_identifier(node.name),
        "address": node.address,
        "kind": node.kind,
        "kind_enum": KIND_ENUMS[node.kind],
        "unit": node.unit,
        "unit_enum": unit_enum(node.unit),
        "has_endstop": int(stepper and node.endstop),
        "lo": lo,
        "hi": hi,
        "home": home,
        "lo_si": f"{node.lo:.6g}",
        "hi_si": f"{node.hi:.6g}",
        "home_si": f"{node.home:.6g}",
        "steps_per_unit": _c_float(spu),
        "max_speed": _steps_per_second(
            node.max_speed, DEFAULT_SPEED.get(node.kind, 1.0), spu, STEPPER_MAX_SPEED
        )
        if stepper
        else 0,
        "max_accel": _steps_per_second(
            node.max_accel, DEFAULT_ACCEL.get(node.kind, 1.0), spu, STEPPER_MAX_ACCEL
        )
        if stepper
        else 0,
    }


def _template(name: str = "nodes.h.j2") -> jinja2.Template:
    text = data_text("templates", name)
    env = jinja2.Environment(
        keep_trailing_newline=True, undefined=jinja2.StrictUndefined, autoescape=False
    )
    return env.from_string(text)


def _compiler_name() -> str:
    return f"mperlc {VERSION}"


def emit_firmware(module: str, nodes: list[NodeSpec], source: str) -> dict[str, str]:
    """Render the node header of ``module``; returns ``{"firmware/<module>_nodes.h": text}``.

    ``source`` is the .mperl file; the header's comment names it (its name, not its path).  Raises ValueError for a node
    that the firmware could not hold (bad kind, unit, address, limits, or duplicate address).
    """
    entries = [_entry(n) for n in nodes]
    addresses = [n.address for n in nodes]
    if len(set(addresses)) != len(addresses):
        raise ValueError(f"duplicate bus addresses in {addresses}")
    if sorted(addresses) != list(range(1, len(nodes) + 1)):
        raise ValueError(f"bus addresses must be 1..{len(nodes)}, got {addresses}")
    entries.sort(key=lambda e: int(e["address"]))  # type: ignore[call-overload]
    seen: dict[str, int] = {}
    for e in entries:  # `A_B.c` and `A.B_c` would share a macro: keep both, apart
        macro = str(e["macro"])
        if macro in seen:
            e["macro"] = f"{macro}_{e['address']}"
        seen[macro] = int(e["address"])  # type: ignore[call-overload]
    ident = re.sub(r"[^A-Za-z0-9_]", "_", module)
    text = _template().render(
        module=ident,
        guard=f"MPERL_{ident.upper()}_NODES_H",
        compiler=c_comment(_compiler_name()),
        source=c_comment(PurePath(source).name),  # its name only: no folder of the machine
        nodes=entries,
    )
    return {f"firmware/{ident}_nodes.h": text}


def hardware_header() -> str:
    """``firmware/src/mperl_hardware.h``: the hardware table's numbers and enums in C."""
    return _template("hardware.h.j2").render(
        compiler=c_comment(_compiler_name()),
        micro=MICRO,
        micro_float=_c_float(float(MICRO)),
        broadcast=hardware.BROADCAST,
        host=hardware.HOST,
        first_node=hardware.FIRST_NODE,
        max_node=hardware.MAX_NODE,
        tick_hz=hardware.STEPPER_TICK_HZ,
        control_hz=hardware.STEPPER_CONTROL_HZ,
        kinds=[{"enum": kind_enum(k), "code": c} for k, c in hardware.KIND_CODES.items()],
        units=[{"enum": unit_enum(u), "code": c} for u, c in hardware.UNIT_CODES.items()],
        steppers=[kind_enum(k) for k in STEPPERS],
    )


if __name__ == "__main__":  # rewrite the checked-in C table from the Python one
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    (root / HARDWARE_HEADER).write_text(hardware_header())
    print(f"wrote {HARDWARE_HEADER}")
