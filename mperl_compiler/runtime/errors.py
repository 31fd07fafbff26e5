"""The errors a controller raises: every one derives from ``MperlError`` (contract §4).

One module, so that the kinematics, the bus and the robot raise the same classes and an
inlined controller defines each once."""

from __future__ import annotations

import math


# --------------------------------------------------------------------------- errors
class MperlError(Exception):
    """Base of every error the controller raises."""


class Unreachable(MperlError):
    """No configuration inside the joint limits reaches the target."""

    def __init__(self, message: str, residual: float = math.inf):
        super().__init__(message)
        self.residual = residual


class LimitError(MperlError, ValueError):
    """An actuator value given to ``forward``/``actuate`` lies outside its limits."""


class AssemblyError(MperlError):
    """The mechanism cannot be assembled with the given actuator values."""

    def __init__(self, message: str, residual: float = math.inf):
        super().__init__(message)
        self.residual = residual


class SingularityError(MperlError):
    """A motion passes through or too near a singular configuration."""


class ArgumentError(MperlError, TypeError, ValueError):
    """An argument of the wrong kind or shape: a target that is not a point or a 4x4 pose,
    actuator values that are not a mapping of names to numbers, a bad ``steps`` or
    ``solver``.  (Also a ``TypeError`` and a ``ValueError``, as Python's own would be.)"""


class ParameterError(MperlError, KeyError):
    """A parameter name that the robot does not have."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


# --------------------------------------------------------------------------- the bus


class BusError(MperlError):
    """Something went wrong on the node bus."""


class FrameError(BusError):
    """Bytes that are not a well-formed frame."""


class NodeTimeout(BusError):
    """A node did not answer, even after the retries; every node has been sent STOP."""

    def __init__(self, message: str, address: int, name: str | None, command: int) -> None:
        super().__init__(message)
        self.address = address
        self.name = name
        self.command = command


class NodeError(BusError):
    """A node answered, and refused the command (``status`` says why); or the host found
    the node in a state it did not put it in (``NodeRestarted``)."""

    def __init__(
        self, message: str, address: int, name: str | None, command: int, status: int
    ) -> None:
        super().__init__(message)
        self.address = address
        self.name = name
        self.command = command
        self.status = status


class NodeRestarted(NodeError):
    """A node restarted (its boot count changed, or it reports a watchdog reset) or lost its
    reference (homed before, unhomed now, no HOME sent): its position is no longer the one
    the host knows.  Every node has been sent STOP.  ``status`` is -1: the node refused
    nothing; the host found it so."""


class StateUnknown(MperlError):
    """The controller does not know where the robot is: a bus error after which the nodes
    could not all be read back, or a node that restarted or lost its reference.  Moves and
    the state (``configuration``, ``pose``, ``state``) are refused until ``home()`` (or
    ``sync()``, where every node answers and is homed) succeeds."""


def shown(value) -> str:
    """``repr`` of a value, cut to 60 characters, for the messages above."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."
