"""The shipped Foxglove layout (docs/foxglove/kroco_layout.json) is a layout of the
bridge's channels: valid JSON in Foxglove's layout shape, every panel placed in the
tree configured, and every topic it names one kroco-foxglove serves (or takes)."""

from __future__ import annotations

import json
import re
from pathlib import Path

from kroco_ros.messages import topics

LAYOUT = Path(__file__).resolve().parents[2] / 'docs' / 'foxglove' / 'kroco_layout.json'
#: The bridge's channels (nodes/foxglove_bridge.py), and the client channel it takes.
SERVED = {
    '/' + t
    for t in (
        topics.WRENCH,
        topics.POSE,
        topics.GRIPPER,
        topics.CONTACT_WINDOWS,
        topics.SKILL_LABELS,
        topics.SKILL_CORRECTION_RECEIPTS,
        topics.SKILL_INSTANCES,
        topics.SKILL_CORRECTIONS,
    )
}


def _leaves(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    assert set(node) >= {'first', 'second', 'direction'}, node
    return _leaves(node['first']) + _leaves(node['second'])


def test_the_layout_places_every_panel_and_names_only_the_bridges_topics():
    doc = json.loads(LAYOUT.read_text())
    panels = _leaves(doc['layout'])
    assert sorted(panels) == sorted(doc['configById'])
    kinds = {p.split('!')[0] for p in panels}
    assert {'Plot', 'StateTransitions', '3D', 'Publish'} <= kinds
    text = json.dumps(doc['configById'])
    named = set(re.findall(r'"(/[a-z_]+)[".]', text))
    assert named, 'no topics in the layout'
    assert named <= SERVED, named - SERVED
    forces = [p['value'] for p in doc['configById']['Plot!kroco_force']['paths']]
    assert {f'/wrench.force.{c}' for c in 'xyz'} <= set(forces)
