"""The program as the checker builds it: components, connections, chains, systems, the
statements' anchors, end effector, home and actions, and the settings.  Sizes are counted as
components are made, so a file past a limit stops at the component that crosses it."""

from __future__ import annotations

from dataclasses import dataclass, field

from ...diagnostics import SourceError, Span
from ...ir import Action, Anchor, Chain, Component, Home, Param, Program
from ...kinds import Arg
from ..limits import MAX_COMPONENTS, MAX_JOINT_VARIABLES, MAX_NODES
from .names import module_name
from .values import TooLarge


@dataclass
class Draft:
    """Everything a Program holds, filled statement by statement."""

    components: dict[str, Component] = field(default_factory=dict)
    recipes: dict[str, tuple[str, list[Arg]]] = field(default_factory=dict)  # for Clone
    edges: dict[tuple[str, str], Span | None] = field(default_factory=dict)  # in source order
    chains: list[Chain] = field(default_factory=list)
    systems: dict[str, list[str]] = field(default_factory=dict)
    anchors: list[Anchor] = field(default_factory=list)
    end_effector: str | None = None
    end_effector_span: Span | None = None
    task: tuple[str, ...] | None = None  # EndEffector(X, task=(...))
    task_span: Span | None = None
    home_ir: Home | None = None
    actions: list[Action] = field(default_factory=list)
    options: dict[str, object] = field(default_factory=dict)
    option_spans: dict[str, Span] = field(default_factory=dict)
    joint_count: int = 0  # joint variables and bus nodes so far (see count_sizes)
    node_count: int = 0

    def edge(self, a: str, b: str, span: Span | None) -> None:
        self.edges.setdefault((a, b), span)

    def connect(self, edges: list[tuple[str, str]], span: Span | None) -> None:
        for a, b in edges:
            self.edge(a, b, span)

    def record_chain(self, name: str, components: list[str], span: Span | None) -> None:
        """List a chain the file writes (a single component is no chain)."""
        if len(components) >= 2:
            self.chains.append(Chain(name, list(components), span))
            self.systems.setdefault(name, list(components))

    def parameters(self) -> dict[str, Param]:
        """Every parameter of every component, by its full name."""
        return {p.name: p for c in self.components.values() for p in c.params}

    def add_component(self, component: Component, kind: str, args: list[Arg]) -> None:
        if component.name in self.components:
            raise SourceError(
                f"the name '{component.name}' is already taken by a component made earlier",
                component.span,
            )
        self.components[component.name] = component
        self.recipes[component.name] = (kind, args)
        self.count_sizes(component)

    def count_sizes(self, component: Component) -> None:
        """Stop at the component that takes the program past a size limit (``limits``):
        raised as a fatal error, so that a file of 10,000 components is answered at once."""
        self.joint_count += sum(p.dynamic for p in component.params)
        self.node_count += sum(
            p.role in ("actuated", "sensed", "measured") for p in component.params
        )
        problem = self._size_problem()
        if problem is not None:
            raise TooLarge(SourceError(problem, component.span))

    def _size_problem(self) -> str | None:
        if len(self.components) > MAX_COMPONENTS:
            return f"this is component {len(self.components):,}; a robot has at most {MAX_COMPONENTS:,}"
        if self.joint_count > MAX_JOINT_VARIABLES:
            return (
                f"this takes the robot to {self.joint_count:,} joint variables; the solvers take"
                f" at most {MAX_JOINT_VARIABLES:,}"
            )
        if self.node_count > MAX_NODES:
            return (
                f"this is the robot's motor or sensor number {self.node_count}, but the bus"
                f" addresses only {MAX_NODES} nodes (1 to {MAX_NODES}; 0 is broadcast, 127 the host)"
            )
        return None

    def program(self, path: str) -> Program:
        """The finished Program of the file ``path``."""
        return Program(
            path=path,
            module=module_name(path),
            components=self.components,
            edges=list(self.edges),
            chains=self.chains,
            systems=self.systems,
            anchors=self.anchors,
            end_effector=self.end_effector,
            end_effector_span=self.end_effector_span,
            task=self.task,
            task_span=self.task_span,
            home=self.home_ir,
            actions=self.actions,
            options=self.options,
        )
