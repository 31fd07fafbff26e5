"""Closed-form legs of parallel robots (``common.py``: what they share)."""

from .common import _intersect, _nearest, _pick
from .crank import CrankLegs
from .distance import DistanceLegs
from .point import PointLegs

__all__ = ["CrankLegs", "DistanceLegs", "PointLegs", "_intersect", "_nearest", "_pick"]
