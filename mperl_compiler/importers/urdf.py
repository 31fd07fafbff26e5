"""URDF in: a URDF's kinematic chain as a readable ``.mperl`` source (``mperlc import``).

A URDF describes a tree of links joined by joints, each joint placed by an ``<origin>``
(``xyz``, and ``rpy`` as fixed-axis roll, pitch, yaw: ``R_z(yaw)·R_y(pitch)·R_x(roll)``,
the same order as the contract's ``Link``) and turning about (or sliding along) its
``<axis>`` in the frame after the origin.  So one joint becomes

* ``Link(x=, y=, z=, roll=, pitch=, yaw=)`` for its origin (left out where it is the
  identity),
* ``Revolute(yaw|pitch|roll in (lo, hi), actuated)`` or ``Prismatic(z|y|x in (lo, hi),
  actuated)`` for an axis along +z, +y or +x, the negated name (``-pitch``) for -z, -y, -x,
  and ``Revolute(axis=(ax, ay, az), angle in (lo, hi), actuated)`` (``Prismatic(axis=...,
  distance in ...)``) for any other direction: one component per joint, its value the URDF's;
* a fixed joint is its origin's ``Link`` alone.

Only the chain from the root link to the tip (``tip``, or the tree's only leaf) is written;
a mimic joint on it is refused (the language has no coupled joints: the message names what to
write instead), as are floating and planar joints.  Numbers are copied as the URDF writes them, so the source's forward
kinematics equals the URDF's.

Errors (not XML, a missing parent, a link with two parents, a cycle, a bad number) are
:class:`~mperl_compiler.diagnostics.SourceError`s with the element's line and column in the
URDF, for the command line to print like any source error.
"""

from __future__ import annotations

import math
import re
import xml.parsers.expat
from dataclasses import dataclass, field
from pathlib import Path

from ..diagnostics import SourceError, Span

# Joint kinds the language has, and the names of their axes (contract §1).
_REVOLUTE_AXES = {0: "roll", 1: "pitch", 2: "yaw"}
_PRISMATIC_AXES = {0: "x", 1: "y", 2: "z"}
# An axis this close to a unit axis (after normalising) is taken as that axis.
_AXIS_TOL = 1e-12


@dataclass
class Element:
    """One XML element with its place in the file (1-based line and column)."""

    tag: str
    attrib: dict[str, str]
    line: int
    column: int
    children: list[Element] = field(default_factory=list)

    def find(self, tag: str) -> Element | None:
        return next((c for c in self.children if c.tag == tag), None)

    @property
    def span(self) -> Span:
        return Span(self.line, self.column)


@dataclass
class Joint:
    """A URDF joint, its numbers checked."""

    name: str
    kind: str  # revolute, continuous, prismatic, fixed
    parent: str
    child: str
    xyz: tuple[str, str, str]
    rpy: tuple[str, str, str]
    axis: tuple[float, float, float]  # normalised
    axis_text: tuple[str, ...]  # as the URDF writes it
    lower: str | None
    upper: str | None
    element: Element


@dataclass
class Imported:
    """What :func:`import_urdf` returns: the source and how its names map to the URDF's."""

    source: str
    # URDF joint name -> the parameter of the source (``shoulder_pan_joint.yaw``), moving
    # joints only, in chain order.
    parameters: dict[str, str]
    root: str
    tip: str


def parse_xml(text: str) -> Element:
    """The element tree of ``text``, with line and column on every element (expat; the
    standard library's ElementTree keeps no positions)."""
    parser = xml.parsers.expat.ParserCreate()
    stack: list[Element] = []
    root: list[Element] = []

    def start(tag, attrib):
        element = Element(
            tag, dict(attrib), parser.CurrentLineNumber, parser.CurrentColumnNumber + 1
        )
        if stack:
            stack[-1].children.append(element)
        else:
            root.append(element)
        stack.append(element)

    def end(_tag):
        stack.pop()

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    try:
        parser.Parse(text, True)
    except xml.parsers.expat.ExpatError as error:
        message = xml.parsers.expat.ErrorString(error.code)
        raise SourceError(f"not a URDF: {message}", Span(error.lineno, error.offset + 1)) from None
    return root[0]


def _numbers(element: Element, attribute: str, count: int, default: str) -> tuple[str, ...]:
    """An attribute of ``count`` numbers (``xyz="0 0 0.1"``), each checked to be finite;
    the text of each is kept, so the source says what the URDF says."""
    text = element.attrib.get(attribute, default)
    parts = text.split()
    if len(parts) != count:
        raise SourceError(
            f'<{element.tag} {attribute}="{text}">: expected {count} numbers', element.span
        )
    for part in parts:
        try:
            value = float(part)
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            raise SourceError(
                f"<{element.tag} {attribute}=\"{text}\">: '{part}' is not a number", element.span
            )
    return tuple(parts)


def _joint(element: Element) -> Joint:
    name = element.attrib.get("name")
    if not name:
        raise SourceError("<joint> without a name", element.span)
    kind = element.attrib.get("type", "")
    if kind in ("floating", "planar"):
        raise SourceError(
            f"joint '{name}' is {kind}: only revolute, continuous, prismatic and fixed joints"
            " can be imported",
            element.span,
        )
    if kind not in ("revolute", "continuous", "prismatic", "fixed"):
        raise SourceError(f"joint '{name}' has an unknown type '{kind}'", element.span)
    links = {}
    for role in ("parent", "child"):
        tag = element.find(role)
        if tag is None or not tag.attrib.get("link"):
            raise SourceError(f"joint '{name}' has no <{role} link=...>", element.span)
        links[role] = tag.attrib["link"]
    origin = element.find("origin")
    xyz = _numbers(origin, "xyz", 3, "0 0 0") if origin is not None else ("0", "0", "0")
    rpy = _numbers(origin, "rpy", 3, "0 0 0") if origin is not None else ("0", "0", "0")
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)  # the URDF default
    axis_text: tuple[str, ...] = ("1", "0", "0")
    lower = upper = None
    if kind != "fixed":
        tag = element.find("axis")
        if tag is not None:
            axis_text = _numbers(tag, "xyz", 3, "1 0 0")
            axis = tuple(float(v) for v in axis_text)
            norm = math.sqrt(sum(v * v for v in axis))
            if norm < 1e-9:
                raise SourceError(f"joint '{name}': its axis is zero", tag.span)
            axis = tuple(v / norm for v in axis)
        limit = element.find("limit")
        if kind in ("revolute", "prismatic"):
            if limit is None:
                raise SourceError(f"{kind} joint '{name}' has no <limit>", element.span)
            lower = _numbers(limit, "lower", 1, "0")[0]
            upper = _numbers(limit, "upper", 1, "0")[0]
            if not float(lower) < float(upper):
                raise SourceError(
                    f"joint '{name}': its lower limit {lower} is not below its upper {upper}",
                    limit.span,
                )
    return Joint(
        name,
        kind,
        links["parent"],
        links["child"],
        xyz,
        rpy,
        axis,
        axis_text,
        lower,
        upper,
        element,
    )


def read_tree(root: Element) -> tuple[dict[str, Element], dict[str, Joint]]:
    """Links by name and joints by child link, checked to form one tree."""
    if root.tag != "robot":
        raise SourceError(f"not a URDF: the root element is <{root.tag}>, not <robot>", root.span)
    links: dict[str, Element] = {}
    joints: dict[str, Joint] = {}  # by child link
    for element in root.children:
        if element.tag == "link":
            name = element.attrib.get("name")
            if not name:
                raise SourceError("<link> without a name", element.span)
            if name in links:
                raise SourceError(f"link '{name}' is declared twice", element.span)
            links[name] = element
    names: set[str] = set()
    for element in root.children:
        if element.tag != "joint":
            continue
        joint = _joint(element)
        if joint.name in names:
            raise SourceError(f"joint '{joint.name}' is declared twice", element.span)
        names.add(joint.name)
        for role, link in (("parent", joint.parent), ("child", joint.child)):
            if link not in links:
                raise SourceError(
                    f"joint '{joint.name}': its {role} link '{link}' is not declared", element.span
                )
        if joint.child in joints:
            first = joints[joint.child].name
            raise SourceError(
                f"link '{joint.child}' has two parents (joints '{first}' and '{joint.name}'):"
                " a URDF is a tree, so a closed loop cannot be imported",
                element.span,
            )
        joints[joint.child] = joint
    if not links:
        raise SourceError("the URDF has no links", root.span)
    # Every link reaches a root through its parents, or the joints close a cycle.
    for start in links:
        seen, link = {start}, start
        while link in joints:
            link = joints[link].parent
            if link in seen:
                joint = joints[link]
                raise SourceError(
                    f"joint '{joint.name}' closes a cycle through link '{link}'",
                    joint.element.span,
                )
            seen.add(link)
    return links, joints


def chain(links, joints, tip: str | None, root: Element) -> list[Joint]:
    """The joints from the root link to ``tip`` (or the only leaf)."""
    roots = [name for name in links if name not in joints]
    if len(roots) != 1:
        raise SourceError(
            f"the URDF has {len(roots)} root links ({', '.join(roots)}): expected one", root.span
        )
    if tip is None:
        parents = {j.parent for j in joints.values()}
        leaves = [name for name in links if name not in parents]
        if len(leaves) != 1:
            shown = ", ".join(leaves[:12]) + (" ..." if len(leaves) > 12 else "")
            raise SourceError(
                f"the URDF's tree has {len(leaves)} leaves ({shown}): say which is the end"
                " effector with --tip LINK",
                root.span,
            )
        tip = leaves[0]
    elif tip not in links:
        from ..diagnostics import did_you_mean

        raise SourceError(f"no link '{tip}' in the URDF{did_you_mean(tip, links)}", root.span)
    path = []
    link = tip
    while link in joints:
        path.append(joints[link])
        link = joints[link].parent
    path.reverse()
    for joint in path:
        mimic = joint.element.find("mimic")
        if mimic is not None:
            raise SourceError(
                f"joint '{joint.name}' mimics joint '{mimic.attrib.get('joint', '?')}': mperl"
                " has no coupled joints (one motor, several joints); import the chain to a link"
                " before it (--tip), or remove the <mimic> to give the joint a motor of its own"
                " (robot.actuate drives both)",
                mimic.span,
            )
    return path


# ---------------------------------------------------------------- writing the source
def _identifier(name: str, taken: set[str]) -> str:
    """A name the language accepts, unused so far: ``\\W`` becomes ``_``; a leading digit,
    a reserved word or a name taken gets a suffix."""
    from ..frontend import RESERVED

    out = re.sub(r"\W", "_", name) or "joint"
    if out[0].isdigit():
        out = "_" + out
    base, k = out, 2
    while out in taken or out in RESERVED or out in ("component", "in", "Arm"):
        out = f"{base}_{k}"
        k += 1
    taken.add(out)
    return out


def _number(text: str) -> str:
    """A URDF number as the source writes it: as given, without a redundant sign or zeros
    (``0.000`` is ``0``); a multiple of π/4 to the last bit by name."""
    value = float(text)
    named = _float(value)
    if value == 0.0 or "pi" in named:
        return named
    return text.lstrip("+") if re.fullmatch(r"[+-]?[0-9.eE+-]+", text) else repr(value)


_PI_NAMES = {
    k / 4: name
    for k, name in (
        (1, "pi/4"),
        (2, "pi/2"),
        (3, "3*pi/4"),
        (4, "pi"),
        (6, "3*pi/2"),
        (8, "2*pi"),
    )
}


def _float(value: float) -> str:
    """An angle as the source writes it: a multiple of π/4 (to the last bit) by name, else
    the shortest exact float."""
    for k, name in _PI_NAMES.items():
        for sign, prefix in ((1.0, ""), (-1.0, "-")):
            if abs(value - sign * k * math.pi) <= 1e-15 * max(1.0, abs(value)):
                return prefix + name
    return "0" if value == 0.0 else repr(value)


def _link(values: dict[str, str]) -> str | None:
    """``Link(...)`` with the nonzero entries, or None for the identity."""
    args = [f"{k}={v}" for k, v in values.items() if v != "0"]
    return f"Link({', '.join(args)})" if args else None


def _joint_axis(joint: Joint) -> tuple[str, str]:
    """The joint's axis as the source writes it: its variable (``yaw``, ``-pitch``,
    ``angle``) and the ``axis=(...)`` argument (empty for a unit axis)."""
    names = _PRISMATIC_AXES if joint.kind == "prismatic" else _REVOLUTE_AXES
    for k in range(3):
        for sign, prefix in ((1.0, ""), (-1.0, "-")):
            if abs(joint.axis[k] - sign) < _AXIS_TOL:
                return prefix + names[k], ""
    free = "distance" if joint.kind == "prismatic" else "angle"
    return free, f"axis=({', '.join(_number(t) for t in joint.axis_text)}), "


def _joint_line(joint: Joint, name: str) -> tuple[str, str]:
    """The source line of a moving joint named ``name``, and its variable's local name."""
    kind = "Prismatic" if joint.kind == "prismatic" else "Revolute"
    variable, axis = _joint_axis(joint)
    if joint.kind == "continuous":  # a whole turn that wraps round: every angle
        angle = "" if variable == "angle" else f"{variable}, "
        line = f"{name} = {kind}({axis}{angle}continuous, actuated)"
    else:
        bounds = f"({_number(joint.lower)}, {_number(joint.upper)})"
        line = f"{name} = {kind}({axis}{variable} in {bounds}, actuated)"
    return line, variable.lstrip("-")


def import_urdf(text: str, filename: str, tip: str | None = None) -> Imported:
    """The ``.mperl`` source of the chain from ``text``'s root link to ``tip`` (or its only
    leaf); raises :class:`SourceError` for an error in the URDF."""
    root = parse_xml(text)
    links, joints = read_tree(root)
    path = chain(links, joints, tip, root)
    root_link = next(name for name in links if name not in joints)
    tip_link = path[-1].child if path else root_link
    moving = [j for j in path if j.kind != "fixed"]
    if not moving:
        raise SourceError(
            f"no moving joint between '{root_link}' and '{tip_link}': nothing to control",
            root.span,
        )
    robot = root.attrib.get("name", Path(filename).stem)
    taken: set[str] = set()
    lines = [
        f"# {robot}: imported from {Path(filename).name} by `mperlc import`, the chain from link",
        f"# '{root_link}' (anchored at the origin) to link '{tip_link}' (the end effector).",
        "# Each joint's origin is a Link, each joint one component about (along) the URDF's",
        "# axis, so joint values are the URDF's.",
        "",
    ]
    items: list[str] = []
    parameters: dict[str, str] = {}
    for joint in path:
        origin = _link(
            {
                "x": _number(joint.xyz[0]),
                "y": _number(joint.xyz[1]),
                "z": _number(joint.xyz[2]),
                "roll": _number(joint.rpy[0]),
                "pitch": _number(joint.rpy[1]),
                "yaw": _number(joint.rpy[2]),
            }
        )
        if joint.kind == "fixed":
            if origin is not None:
                items.append(f"{origin}  # {joint.name} (fixed)")
            continue
        if origin is not None:
            items.append(origin)
        name = _identifier(joint.name, taken)
        line, variable = _joint_line(joint, name)
        lines.append(line)
        parameters[joint.name] = f"{name}.{variable}"
        items.append(name)
    lines.append("")
    lines.append("Arm = (")
    for k, item in enumerate(items):
        code, _, comment = item.partition("  # ")
        arrow = "    " if k == 0 else "    -> "
        lines.append(f"{arrow}{code}" + (f"  # {comment}" if comment else ""))
    lines.append(")")
    lines.append("")
    lines.append("Anchor(Arm.head, (0, 0, 0))")
    lines.append("EndEffector(Arm.tail)")
    return Imported("\n".join(lines) + "\n", parameters, root_link, tip_link)


__all__ = ["Imported", "import_urdf"]
