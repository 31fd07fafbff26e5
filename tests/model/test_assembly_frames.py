"""The assembly is placed where the kinematic model says: every component's frames at home,
as handed to the mesh backend, agree with the anchors, with each other along every edge, and
with the generated controller's own end-effector pose."""

from __future__ import annotations

import numpy as np
import pytest

from mperl_compiler.backends.mesh_bridge import part_specs
from mperl_compiler.runtime.se3 import pose_matrix
from tests.robots import EXAMPLES, analysis, controller_module

STEMS = [p.stem for p in EXAMPLES]


@pytest.mark.parametrize("stem", STEMS)
def test_assembly_frames_match_the_model_at_home(stem):
    a = analysis(stem)
    parts, anchors = part_specs(a)
    frames = {p.name: (np.array(p.world_in), np.array(p.world_out)) for p in parts}
    # Anchored components sit on their anchors.
    for anchor in a.program.anchors:
        T_in, _ = frames[anchor.component]
        np.testing.assert_allclose(T_in, pose_matrix(anchor.position, anchor.rpy), atol=1e-9)
    # Along every edge A -> B, B's input is at A's output (at a meeting vertex the arrivals
    # agree at least in position: the closures hold at home).
    for u, v in a.graph.edges():
        if u.startswith("@anchor") or v not in frames:
            continue
        component = a.program.components[v]
        _, out_u = frames[u]
        in_v, _ = frames[v]
        np.testing.assert_allclose(out_u[:3, 3], in_v[:3, 3], atol=1e-6)
        if component.transmits == "pose":
            np.testing.assert_allclose(out_u, in_v, atol=1e-6)
    # The end effector's part ends where the generated controller puts the end effector.
    robot = controller_module(stem).Robot()
    _, ee_out = frames[a.model.end_effector_component]
    np.testing.assert_allclose(ee_out, robot.pose, atol=1e-9)
