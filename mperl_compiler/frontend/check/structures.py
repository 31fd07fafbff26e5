"""Structures: components made by their kind, chains, Clone / Merge / Decompose, indexing and
attributes of structures, and user components expanded.

Naming, beyond CONTRACT §2:

* An inline component is named after the binding it is written in: ``Leg1 = U1 ->
  Prismatic()`` gives ``Leg1.Prismatic1``; in ``S = Merge(A -> Beam(), ...)`` it is
  ``S.Beam1``.
* ``Arm2 = Clone(Arm1, ...)`` names the copy of ``C`` ``Arm2.C``.  A Clone that is not bound
  directly (``S = Merge(Arm1, Clone(Arm1, preserve=R2))``) is named like an inline component
  of kind ``Clone``: its copies are ``S.Clone1.R0``, ...
* A user component ``component Leg(L) = ...`` used as ``Leg1 = Leg(0.5)`` names what it builds
  as if its body were bound to ``Leg1`` (``Leg1.Revolute1``, ``Leg1.Beam1``; a body that is a
  single component is named ``Leg1`` itself); used inline in ``Arm = ... -> Leg(0.5)`` it is
  ``Arm.Leg1`` and its parts ``Arm.Leg1.Revolute1``, ...
* ``Program.chains`` lists every serial chain the file writes: a bound chain under its name,
  an unbound one under ``BINDING.ChainK`` (or its Clone's / instance's name).
* ``Decompose(RS)[i]`` counts from 0, in the order of :func:`.decompose.serial_chains`.

Each step is linear in the size of what it builds (a chain's membership test is a set).
"""

from __future__ import annotations

from itertools import pairwise

from ...diagnostics import SourceError, did_you_mean
from ...graph.decompose import serial_chains
from ...kinds import KINDS, Arg
from .. import ast
from ..evaluate import describe
from ..habits import urdf_habit
from .draft import Draft
from .expressions import Expressions
from .names import Scope, signature
from .values import ChainRec, Structure, UserComponent, describe_value, single


class Structures:
    """Builds the structures of expressions into the draft program."""

    def __init__(self, draft: Draft, expressions: Expressions):
        self.draft = draft
        self.expr = expressions
        self.expanding: list[str] = []  # user components being built (to refuse recursion)

    # ------------------------------------------------------------ components
    def component(self, node: ast.Call, scope: Scope, direct: str | None) -> Structure:
        """``Revolute(...)``: a component of a kind, its arguments checked by the kind."""
        kind = KINDS[node.func]
        habit = urdf_habit(node, lambda expr: self.expr.number(expr, scope))
        if habit is not None:  # axis=, xyz=, rpy=, limit=: say what MPERL writes instead
            raise habit
        args = [self.argument(arg, node.func, scope) for arg in node.args]
        name = direct or scope.fresh(node.func, node.span)
        self.draft.add_component(kind.configure(name, args, node.span), node.func, args)
        return single(name, node.span)

    def argument(self, arg: ast.Argument, kind: str, scope: Scope) -> Arg:
        """One argument of a component as written, for the kind's ``configure`` to check."""
        if isinstance(arg, ast.Positional):
            return self._positional(arg, kind)
        if isinstance(arg, ast.Keyword):
            return self._keyword(arg, kind, scope)
        return self._bound(arg, scope)  # `name in (lo, hi)`: the argument's third form

    def _positional(self, arg: ast.Positional, kind: str) -> Arg:
        node = arg.value
        negated = _negated_name(node)
        if negated is not None and negated in KINDS[kind].axis_choice:
            axis = KINDS[kind].axis_choice[negated]  # `Revolute(-pitch)`: about -y
            return Arg("bound", negated, axis.lo, axis.hi, span=arg.span, negated=True)
        if not isinstance(node, ast.Name):
            raise SourceError(
                f"{kind} takes named arguments (such as length=1 or yaw in (lo, hi)) and flags"
                f" (actuated, sensed), not {describe(node)}",
                arg.span,
            )
        axis = KINDS[kind].axis_choice.get(node.id)
        if axis is not None:  # `Revolute(pitch)`: that axis, with its default bounds
            return Arg("bound", node.id, axis.lo, axis.hi, span=arg.span)
        return Arg("flag", node.id, span=arg.span)

    def _keyword(self, arg: ast.Keyword, kind: str, scope: Scope) -> Arg:
        node = arg.value
        if isinstance(node, ast.Unknown):
            return Arg("unknown", arg.name, span=arg.span)
        if isinstance(node, ast.String):
            return Arg("string", arg.name, value=node.value, span=arg.span)
        if isinstance(node, ast.Tuple) and arg.name == "axis":  # axis=(ax, ay, az)
            value = self.expr.value(node, scope)
            return Arg("vector", arg.name, value=value, span=arg.span, value_span=node.span)
        if isinstance(node, ast.Tuple):
            raise SourceError(
                f"{kind}.{arg.name} takes one number; bounds are written '{arg.name} in (lo, hi)'",
                node.span,
            )
        value = self.expr.number(node, scope)
        return Arg("value", arg.name, value=value, span=arg.span, value_span=node.span)

    def _bound(self, arg: ast.Bound, scope: Scope) -> Arg:
        written = arg.value
        value = (
            self.expr.value(written, scope) if isinstance(written, (ast.Tuple, ast.Name)) else None
        )
        if not _is_pair(value):
            raise SourceError(f"bounds are two numbers: '{arg.name} in (lo, hi)'", written.span)
        if isinstance(written, ast.Tuple):
            lo_span, hi_span = written.items[0].span, written.items[1].span
        else:  # a named pair: point at the name
            lo_span = hi_span = written.span
        return Arg(
            "bound",
            arg.name,
            value[0],
            value[1],
            span=arg.span,
            lo_span=lo_span,
            hi_span=hi_span,
            negated=arg.negated,
        )

    # ------------------------------------------------------------ chains
    def chain(self, node: ast.ChainExpr, scope: Scope, direct: str | None) -> Structure:
        """``A -> B -> C``: each item a component or a serial chain, joined head to tail."""
        if scope.prefix is None:
            raise SourceError(
                "a chain makes new connections; bind it to a name first"
                " (Arm = A -> B) and use the name here",
                node.span,
            )
        parts = [self._serial_part(item, scope) for item in node.items]
        components, edges = self._join(parts, node.arrows)
        label = direct or self.expr.text(node)
        return Structure(components, edges, [ChainRec(components, node.span)], label)

    def _join(self, parts: list[Structure], arrows: list) -> tuple[list[str], list]:
        """Serial parts joined head to tail: the chain's components and edges."""
        components = list(parts[0].chains[0].components)
        seen = set(components)  # (a list's membership per part was quadratic in a long chain)
        edges = list(parts[0].edges)
        for arrow, part in zip(arrows, parts[1:]):
            a, b = components[-1], part.head
            again = next((c for c in part.chains[0].components if c in seen), None)
            if again is not None:
                raise SourceError(
                    f"this chain passes through '{again}' twice, which makes a cycle", arrow
                )
            self.draft.edge(a, b, arrow)
            edges += [*part.edges, (a, b)]
            components += part.chains[0].components
            seen.update(part.chains[0].components)
        return components, edges

    def _serial_part(self, item: ast.Expr, scope: Scope) -> Structure:
        part = self.expr.structure(item, scope, "a chain")
        if not part.serial:
            raise SourceError(
                f"'{part.label}' is a system of {len(part.chains)} chains; a chain joins"
                f" components and serial chains (use {part.label}.head, .tail or"
                f" Decompose({part.label})[i])",
                item.span,
            )
        return part

    def finalize(self, value: Structure, scope: Scope, direct: str | None = None) -> None:
        """Give the chains written inside ``value`` their names and list them in the program."""
        for rec in value.chains:
            if not rec.recorded:
                rec.recorded = True
                rec.name = _chain_name(rec, value, scope, direct)
                self.draft.record_chain(rec.name, rec.components, rec.span)

    # ------------------------------------------------------------ Clone, Merge, Decompose
    def clone(self, node: ast.Call, scope: Scope, direct: str | None) -> Structure:
        """``Clone(RS, preserve=...)``: fresh copies of every component but the preserved."""
        usage = "Clone(RS) or Clone(RS, preserve=C) or Clone(RS, preserve=(C1, C2))"
        (target,), named = signature(node, usage, (1, 1), ("preserve",))
        source = self.expr.structure(target, scope, "Clone")
        self.finalize(source, scope)
        preserved = self._preserved(named["preserve"].value, source, scope) if named else []
        prefix = direct or scope.fresh("Clone", node.span)
        copy = {c: c if c in preserved else f"{prefix}.{c}" for c in source.components}
        self._copy_components(source, copy, preserved, node)
        edges = [(copy[u], copy[v]) for u, v in source.edges]
        self.draft.connect(edges, node.span)
        chains = _copied_chains(source, copy, prefix, node)
        return Structure([copy[c] for c in source.components], edges, chains, prefix)

    def _copy_components(
        self, source: Structure, copy: dict[str, str], preserved: list[str], node: ast.Call
    ) -> None:
        """Make each copy from its original's kind and arguments, checked again."""
        for original in source.components:
            if original in preserved:
                continue
            kind, args = self.draft.recipes[original]
            self.draft.add_component(
                KINDS[kind].configure(copy[original], args, node.span), kind, args
            )

    def _preserved(self, keep: ast.Expr, source: Structure, scope: Scope) -> list[str]:
        preserved: list[str] = []
        for item in keep.items if isinstance(keep, ast.Tuple) else [keep]:
            part = self.expr.structure(item, scope, "preserve")
            if part.single is None:
                raise SourceError("preserve lists components, not chains", item.span)
            if part.single not in source.components:
                raise SourceError(f"'{part.single}' is not part of '{source.label}'", item.span)
            preserved.append(part.single)
        return preserved

    def merge(self, node: ast.Call, scope: Scope, direct: str | None) -> Structure:
        """``Merge(RS1, RS2, ...)``: one system of every component, edge and chain."""
        parts_nodes, _ = signature(node, "Merge(RS1, RS2, ...)", (1, None))
        components: dict[str, None] = {}
        edges: dict[tuple[str, str], None] = {}
        chains: list[ChainRec] = []
        for item in parts_nodes:
            part = self.expr.structure(item, scope, "Merge")
            self.finalize(part, scope)
            components.update(dict.fromkeys(part.components))
            edges.update(dict.fromkeys(part.edges))
            chains += [rec for rec in part.chains if all(rec is not c for c in chains)]
        label = direct or self.expr.text(node)
        return Structure(list(components), list(edges), chains, label)

    def decompose(self, node: ast.Call, scope: Scope, direct: str | None) -> Structure:
        """``Decompose(RS)``: the same system, its chains those of ``serial_chains``."""
        (target,), _ = signature(node, "Decompose(RS)", (1, 1))
        source = self.expr.structure(target, scope, "Decompose")
        self.finalize(source, scope)
        label = direct or self.expr.text(node)
        chains = [
            ChainRec(path, node.span, f"{label}[{i}]", recorded=True)
            for i, path in enumerate(serial_chains(source.components, source.edges))
        ]
        return Structure(list(source.components), list(source.edges), chains, label, True)

    def index(self, node: ast.Index, scope: Scope) -> Structure:
        """``Decompose(RS)[i]``: one of its chains."""
        base = self.expr.value(node.value, scope)
        if not (isinstance(base, Structure) and base.decomposed):
            raise SourceError(
                f"only Decompose(...) can be indexed, not {describe_value(base)}",
                node.value.span,
            )
        rec = base.chains[self._chain_index(node.index, base, scope)]
        path = rec.components
        return Structure(list(path), list(pairwise(path)), [rec], rec.name or base.label)

    def _chain_index(self, index: ast.Expr, base: Structure, scope: Scope) -> int:
        value = self.expr.number(index, scope)
        count = len(base.chains)
        if not value.is_integer():
            raise SourceError(f"an index is a whole number, not {value:g}", index.span)
        if not 0 <= value < count:
            raise SourceError(
                f"'{base.label}' has {count} chain{'s' if count != 1 else ''}; index"
                f" {value:g} is out of range (0 to {count - 1})",
                index.span,
            )
        return int(value)

    # ------------------------------------------------------------ attributes
    def attribute(self, node: ast.Attribute, scope: Scope) -> Structure:
        """``X.head``, ``X.tail``, ``Arm2.R0``: a component of a structure."""
        full = ast.dotted(node)
        if full is not None and full in self.draft.components and scope.owner is None:
            return single(full, node.span)  # a generated name: Arm2.R0, Leg1.Prismatic1
        base = self.expr.value(node.value, scope)
        if not isinstance(base, Structure):
            raise SourceError(f"{describe_value(base)} has no '.{node.attr}'", node.attr_span)
        if node.attr in ("head", "tail"):
            return self._end(base, node)
        self._not_a_parameter(base, node)
        return self._member(base, node)

    def _end(self, base: Structure, node: ast.Attribute) -> Structure:
        if not base.serial:
            raise SourceError(
                f"'{base.label}' has {len(base.chains)} chains, so no single {node.attr};"
                f" use Decompose({base.label})[i].{node.attr}",
                node.attr_span,
            )
        return single(base.head if node.attr == "head" else base.tail, node.span)

    def _not_a_parameter(self, base: Structure, node: ast.Attribute) -> None:
        if base.single is None:
            return
        component = self.draft.components[base.single]
        if any(p.local == node.attr for p in component.params):
            raise SourceError(
                f"'{base.single}.{node.attr}' is a parameter; its value is set by"
                " Actuate(RS, {...}), it is not a component",
                node.span,
            )

    def _member(self, base: Structure, node: ast.Attribute) -> Structure:
        matches = [c for c in base.components if c == node.attr or c.endswith("." + node.attr)]
        if len(matches) == 1:
            return single(matches[0], node.span)
        if len(matches) > 1:
            raise SourceError(f"'{node.attr}' could be any of {', '.join(matches)}", node.attr_span)
        candidates = ["head", "tail", *(c.rpartition(".")[2] for c in base.components)]
        raise SourceError(
            f"'{base.label}' has no component '{node.attr}'{did_you_mean(node.attr, candidates)}",
            node.attr_span,
        )

    # ------------------------------------------------------------ user components
    def instantiate(
        self, definition: UserComponent, node: ast.Call, scope: Scope, direct: str | None
    ) -> Structure:
        """``Leg(0.5)``: the body of ``component Leg(L) = ...`` built with L = 0.5."""
        spec = definition.node
        if spec.name in self.expanding:
            raise SourceError(f"'{spec.name}' is built from itself", node.span)
        values = self._parameters(definition, node, scope)
        instance = direct or scope.fresh(spec.name, node.span)
        body = self._body(spec, Scope(instance, values, owner=spec.name), node)
        if not isinstance(body, Structure):
            raise SourceError(
                f"a component definition is a chain of components, not {describe_value(body)}",
                spec.body.span,
            )
        for rec in body.chains:  # the chains written inside are named after the instance
            if not rec.recorded and rec.hint is None:
                rec.hint = instance
        return Structure(body.components, body.edges, body.chains, instance, body.decomposed)

    def _body(self, spec: ast.ComponentDef, inner: Scope, node: ast.Call) -> object:
        """The value of a user component's body in its own scope (its use noted on errors)."""
        self.expanding.append(spec.name)
        try:
            return self.expr.value(spec.body, inner, direct=inner.prefix)
        except SourceError as error:
            error.notes = (*error.notes, f"in {spec.name}(...) used at line {node.span.line}")
            raise
        finally:
            self.expanding.pop()

    def _parameters(
        self, definition: UserComponent, node: ast.Call, scope: Scope
    ) -> dict[str, float]:
        """A user component's parameters: positional, then by name, then the defaults."""
        spec = definition.node
        names = [p.name for p in spec.params]
        usage = f"{spec.name}({', '.join(names)})"
        values = self._positional_parameters(spec.name, names, usage, node, scope)
        for arg in node.args:
            if not isinstance(arg, ast.Positional):
                self._named_parameter(arg, spec.name, names, usage, values, scope)
        defaults = {n: self._default(definition, n, usage, node) for n in names if n not in values}
        return values | defaults

    def _positional_parameters(
        self, kind: str, names: list[str], usage: str, node: ast.Call, scope: Scope
    ) -> dict[str, float]:
        positional = [a for a in node.args if isinstance(a, ast.Positional)]
        if len(positional) > len(names):
            plural = "s" if len(names) != 1 else ""
            raise SourceError(
                f"{kind} takes {len(names)} parameter{plural}; usage: {usage}", node.span
            )
        return {name: self.expr.number(a.value, scope) for name, a in zip(names, positional)}

    def _default(self, definition: UserComponent, name: str, usage: str, node: ast.Call) -> float:
        if name not in definition.defaults:
            raise SourceError(
                f"{definition.node.name} needs a value for '{name}'; usage: {usage}", node.span
            )
        return definition.defaults[name]

    def _named_parameter(self, arg, kind: str, names, usage: str, values, scope: Scope) -> None:
        if not isinstance(arg, ast.Keyword) or arg.name not in names:
            raise SourceError(
                f"{kind} has no parameter '{arg.name}'"
                f"{did_you_mean(arg.name, names)}; usage: {usage}",
                arg.span,
            )
        if arg.name in values:
            raise SourceError(f"'{arg.name}' is given twice", arg.span)
        values[arg.name] = self.expr.number(arg.value, scope)


def _copied_chains(
    source: Structure, copy: dict[str, str], prefix: str, node: ast.Call
) -> list[ChainRec]:
    """A Clone's chains: named after the Clone (one chain) or the Clone and the original."""
    several = len(source.chains) > 1
    return [
        ChainRec(
            [copy[c] for c in rec.components],
            node.span,
            hint=f"{prefix}.{rec.name}" if several else prefix,
        )
        for rec in source.chains
    ]


def _negated_name(node: ast.Expr) -> str | None:
    """``pitch`` of a positional ``-pitch``, or None."""
    if isinstance(node, ast.UnaryOp) and node.op == "-" and isinstance(node.operand, ast.Name):
        return node.operand.id
    return None


def _chain_name(rec: ChainRec, value: Structure, scope: Scope, direct: str | None) -> str:
    """A chain's name: its hint (a Clone's, an instance's), the binding's for a serial
    value, else ``PREFIX.ChainK``."""
    if rec.hint is not None:
        return rec.hint
    if direct is not None and value.serial:
        return direct
    return scope.fresh("Chain", rec.span)


def _is_pair(value: object) -> bool:
    """Two numbers (a joint's bounds)."""
    return isinstance(value, tuple) and len(value) == 2 and all(isinstance(v, float) for v in value)
