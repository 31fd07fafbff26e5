"""Simulated devices: what ``Robot()`` drives and reads when it has no bus."""

from __future__ import annotations


class VirtualDevice:
    """A simulated node: an actuator follows its target at once; an encoder reports
    ``value``, the simulated joint's angle (``Robot`` sets it as the mechanism moves)."""

    def __init__(self, name: str, role: str, value: float = 0.0):
        self.name = name
        self.role = role
        self.value = value

    def set_target(self, value: float) -> None:
        self.value = value

    def read(self) -> float:
        return self.value


class VirtualFlexSensor(VirtualDevice):
    """A FlexBeam's load cell: the bend angle is proportional to the load hung on it."""

    def __init__(self, name: str, compliance: float = 0.02):
        super().__init__(name, "measured")
        self.compliance = compliance  # rad per unit load
        self.load = 0.0

    def read(self) -> float:
        return self.compliance * self.load
