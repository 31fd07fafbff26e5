"""The range every quantity of a source may take, decided once, and the sizes of an input the
compiler answers for (issue 14).

A number outside its range is a source error at that number (``file:line:col``), found by the
front end, so that no later stage -- the solvers, the meshes, the nodes' 32-bit integers --
ever sees it.  ``docs/design.md`` ("Limits") gives the reasons; in short:

* **Lengths** (a beam, a link's offset, a slide's or cable's bounds, an anchor, a home, a
  target) lie within ±1000 m: a kilometre-long robot is a mistake of units, and inside this
  every product the solvers form (squares, Jacobians of 1000 joints) stays far from overflow.
  A positive length (a beam's) is at least 1 µm, the nodes' unit.
* **Angles** (a link's turn, an ``rpy``, a hinge's bounds) lie within ±1000 rad (159 turns):
  beyond that a float's turn loses its micro-radians, and a joint's bounds must fit the nodes'
  micro-units anyway.
* Both are inside the nodes' 32-bit micro-units, ±2147.483647 (``NODE_RANGE``), so every
  joint's limits and home fit the firmware header; a joint's two bounds must be at least one
  micro-unit apart (the node could not tell them apart otherwise).
* **Scale** (the printed size of one metre) lies within 0.001 to 100.

This module is the front end's: it imports nothing heavy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .runtime.hardware import FIRST_NODE, MAX_NODE, MICRO  # the one hardware table

NODE_RANGE = (2**31 - 1) / MICRO  # the largest magnitude a node's int32 micro-units hold


@dataclass(frozen=True)
class Quantity:
    """A kind of number and its range: ``|v| <= largest``; a positive one ``>= smallest``."""

    name: str  # "length", "angle", "scale": for messages
    unit: str
    largest: float
    smallest: float  # the least positive value, where the number must be positive

    def problem(self, value: float, positive: bool = False) -> str | None:
        """Why ``value`` is out of range (a phrase for a message), or None."""
        if not math.isfinite(value):
            return f"{value} is not a finite number"
        if positive and value <= 0:
            return f"{_show(value)} {self.unit} is not positive"
        if abs(value) > self.largest:
            return (
                f"{_show(value)} {self.unit} is out of range: {self.name}s lie within"
                f" ±{_show(self.largest)} {self.unit}"
            )
        if positive and value < self.smallest:
            return (
                f"{_show(value)} {self.unit} is too small: {self.name}s are at least"
                f" {_show(self.smallest)} {self.unit}"
            )
        return None


LENGTH = Quantity("length", "m", 1000.0, 1e-6)
ANGLE = Quantity("angle", "rad", 1000.0, 1e-6)
SCALE_RANGE = (0.001, 100.0)
QUANTITIES = {"m": LENGTH, "rad": ANGLE}

assert max(LENGTH.largest, ANGLE.largest) < NODE_RANGE  # joint limits fit the nodes


def bounds_problem(lo: float, hi: float) -> str | None:
    """Why a joint's bounds ``(lo, hi)`` cannot be a node's limits, or None: they must be
    at least one micro-unit apart once counted in micro-units."""
    if round(hi * MICRO) <= round(lo * MICRO):
        return (
            f"the bounds ({_show(lo)}, {_show(hi)}) are less than one micro-unit (1e-6) apart;"
            " a node could not tell them apart"
        )
    return None


def scale_problem(value: float) -> str | None:
    """Why ``value`` cannot be the print scale, or None."""
    low, high = SCALE_RANGE
    if not (math.isfinite(value) and low <= value <= high):
        return (
            f"the scale (the printed size of one metre) must be from {_show(low)} to"
            f" {_show(high)}, not {_show(value)}"
        )
    return None


# ---------------------------------------------------------------- sizes of an input
# Past these, an input is refused at once with a source error at the place it crosses the
# limit (tests/test_limits.py); benchmarks/bench_limits.py shows that inputs up to them
# answer in seconds.  docs/design.md ("Limits") says why each is where it is.
MAX_SOURCE_BYTES = 500_000  # a robot is a page; half a megabyte is a generated file gone wrong
MAX_LINES = 50_000
MAX_TOKENS = 50_000  # the whole file: lark parses about 15,000 tokens a second here
MAX_STATEMENT_TOKENS = 20_000  # one statement (a long Merge(...), a sum of 10,000 terms)
MAX_COMPONENTS = 2_500  # a 1,000-joint chain with a beam between joints is 2,000
MAX_JOINT_VARIABLES = 1_000  # every joint variable: the solvers' unknowns
MAX_NODES = MAX_NODE - FIRST_NODE + 1  # actuated, sensed or measured parameters: bus
# addresses 1..126, 0 is broadcast and 127 the host (docs/protocol.md)
MAX_WARNINGS = 10  # of one kind: the rest are counted in one more


def _show(value: float) -> str:
    return f"{value:g}"
