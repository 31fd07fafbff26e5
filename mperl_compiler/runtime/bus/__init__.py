"""The host side of the node bus (``docs/protocol.md``): ``protocol.py`` (frames, CRC,
commands), ``emulator.py`` (a simulated node), ``transports.py`` (the serial port),
``buses.py`` (``VirtualBus``, ``SerialBus``, ``MixedBus``).  This package's namespace holds
all of their names, and the bus errors, as the one ``bus`` module did."""

from ..errors import BusError, FrameError, NodeError, NodeRestarted, NodeTimeout
from ..hardware import BROADCAST, HOST, KIND_UNITS, MAX_NODE, MICRO, STEPPER_KINDS
from .buses import Bus, MixedBus, SerialBus, VirtualBus
from .emulator import VirtualNode
from .protocol import *  # noqa: F403
from .transports import PosixSerial, open_serial

__all__ = [
    "BROADCAST",
    "HOST",
    "KIND_UNITS",
    "MAX_NODE",
    "MICRO",
    "STEPPER_KINDS",
    "Bus",
    "BusError",
    "FrameError",
    "MixedBus",
    "NodeError",
    "NodeRestarted",
    "NodeTimeout",
    "PosixSerial",
    "SerialBus",
    "VirtualBus",
    "VirtualNode",
    "open_serial",
]
