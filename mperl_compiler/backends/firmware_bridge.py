"""From the analysis to the firmware backend's node list (see ``mperl_compiler.nodes``)."""

from __future__ import annotations

from dataclasses import asdict


def emit(analysis) -> dict[str, str]:
    from .firmware import NodeSpec, emit_firmware

    nodes = [NodeSpec(**asdict(node)) for node in analysis.nodes]
    return emit_firmware(analysis.program.module, nodes, analysis.program.path)
