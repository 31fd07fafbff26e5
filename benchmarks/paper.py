"""The MPERL paper's published figures (``../shared/paper/tables.csv``), by our example names."""

from __future__ import annotations

import csv
from pathlib import Path

TABLES = Path(__file__).resolve().parent.parent.parent / "shared" / "paper" / "tables.csv"
NAMES = {"cable_robot": "cable_robot_8"}  # ours -> the paper's


def paper_row(robot: str) -> dict[str, str]:
    """The paper's row for one of our examples (empty where the paper has none)."""
    if not TABLES.exists():
        return {}
    with TABLES.open() as f:
        rows = csv.DictReader(line for line in f if not line.startswith("#"))
        return next((r for r in rows if r["robot"] == NAMES.get(robot, robot)), {})
