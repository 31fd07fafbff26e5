"""Recognise robots whose inverse kinematics has a closed form, from the runtime frames.

A platform robot qualifies when the end effector and every closure are *distance legs*
(see ``runtime/legs.py``): the chain to the end effector, and every other leg meeting it at
the platform, read ``M0 · rotations · T(d,0,0) · Rz·Ry·Rx · Mk`` (or, for a planar leg,
``M0 · Rz · T(d,0,0) · Rz · Mk``), and the platform side of
each closure is the end-effector frame times a constant.  Nothing here knows robot names:
a Stewart platform, a cable robot, or any U-P-S / S-P-S hexapod of the user's fits.
"""

from __future__ import annotations

import numpy as np

ROT, TRANS = 0, 1


def _leg(frame: dict) -> dict | None:
    ops, consts = frame["ops"], [np.asarray(c, dtype=float) for c in frame["consts"]]
    if not ops or any(not np.allclose(c, np.eye(4), atol=1e-12) for c in consts[1:-1]):
        return None
    kinds = [(op[0], op[1]) for op in ops]
    slides = [k for k, kind in enumerate(kinds) if kind == (TRANS, 0)]
    if len(slides) != 1 or any(op[3] != 1.0 or op[4] != 0.0 for op in ops):
        return None
    s = slides[0]
    base, end = kinds[:s], kinds[s + 1 :]
    planar = base == [(ROT, 2)] and end == [(ROT, 2)]  # R-P-R: hinges about z at both ends
    spatial = base in ([(ROT, 2), (ROT, 1)], [(ROT, 2), (ROT, 1), (ROT, 0)]) and end == [
        (ROT, 2),
        (ROT, 1),
        (ROT, 0),
    ]
    if not (planar or spatial):
        return None
    return {
        "M0": consts[0],
        "Mk": consts[-1],
        "base": [int(op[2]) for op in ops[:s]],
        "length": int(ops[s][2]),
        "end": [int(op[2]) for op in ops[s + 1 :]],
        "ops": ops,
    }


def distance_legs(runtime: dict) -> dict | None:
    """The ``legs`` data for ``runtime/legs.py``, or None if the robot does not qualify."""
    frames = runtime["frames"]
    ee = _leg(frames[runtime["end_effector"]])
    if ee is None:
        return None
    legs = [
        {
            "M0": ee["M0"],
            "G": np.linalg.inv(ee["Mk"]),
            "base": ee["base"],
            "length": ee["length"],
            "end": ee["end"],
        }
    ]
    for closure in runtime["closures"]:
        if closure["kind"] != "pose":
            return None
        a = frames[closure["a"]]
        other = _leg(frames[closure["b"]])
        platform = _leg(a)
        if other is None or platform is None or platform["ops"] != ee["ops"]:
            return None
        if not np.allclose(platform["M0"], ee["M0"], atol=1e-12):
            return None
        C = np.linalg.inv(ee["Mk"]) @ platform["Mk"]  # frame a = EE · C
        legs.append(
            {
                "M0": other["M0"],
                "G": C @ np.linalg.inv(other["Mk"]),
                "base": other["base"],
                "length": other["length"],
                "end": other["end"],
            }
        )
    used = [v for leg in legs for v in (*leg["base"], leg["length"], *leg["end"])]
    if len(used) != len(set(used)):
        return None
    roles = [v["role"] for v in runtime["variables"]]
    actuated = [i for i, r in enumerate(roles) if r == "actuated"]
    lengths = [leg["length"] for leg in legs]
    if sorted(actuated) != sorted(lengths):
        return None  # the slides must be exactly the actuators
    return {
        "legs": [
            {
                "M0": np.round(leg["M0"], 15).tolist(),
                "G": np.round(leg["G"], 15).tolist(),
                "base": leg["base"],
                "length": leg["length"],
                "end": leg["end"],
            }
            for leg in legs
        ],
        "actuated_rows": [lengths.index(i) for i in actuated],
    }
