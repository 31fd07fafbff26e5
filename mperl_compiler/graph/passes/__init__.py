"""Normalising passes: each a function from a graph to a new graph (inputs are never mutated)."""

from .beyond import beyond_end_effector
from .collapse import Segment, collapse_chains
from .cover import path_cover
from .meet import Meeting, meetings
from .split_anchors import split_anchors

__all__ = [
    "Meeting",
    "beyond_end_effector",
    "Segment",
    "collapse_chains",
    "meetings",
    "path_cover",
    "split_anchors",
]
