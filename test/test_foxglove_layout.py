"""The Foxglove layout in config/foxglove names only topics and fields the bag has."""

from __future__ import annotations

import json
import re
from pathlib import Path

from rosbags.typesys import Stores, get_typestore

from pjm_control import interface as itf

LAYOUT = Path(__file__).resolve().parents[1] / 'config' / 'foxglove' / 'pjm_layout.json'


def _has_field(msgtype: str, fields: list[str]) -> bool:
    store = get_typestore(Stores.ROS2_JAZZY)
    for name in fields:
        spec = {f[0]: f[1] for f in store.fielddefs[msgtype][1]}
        if name not in spec:
            return False
        kind = spec[name]
        msgtype = kind[1] if kind[0] == 2 else msgtype  # Nodetype.NAME: a nested message
    return True


def test_layout_plots_fields_of_interface_topics_and_draws_robot_and_markers() -> None:
    layout = json.loads(LAYOUT.read_text())
    panels = layout['configById']
    script = layout['userNodes']['pjm-epsilon']['sourceCode']
    output = re.search(r'export const output = "([^"]+)"', script).group(1)
    inputs = json.loads(re.search(r'export const inputs = (\[[^\]]*\])', script).group(1))
    assert all(itf.topic(name).msgtype == 'std_msgs/msg/Float64MultiArray' for name in inputs)
    for key, panel in panels.items():
        for path in panel.get('paths', []):
            topic, *fields = path['value'].split('.')
            if topic == output:
                continue
            assert _has_field(itf.topic(topic).msgtype, fields), f'{key}: {path["value"]}'
    three_d = panels['3D!pjm']
    assert three_d['followTf'] == 'odom'
    assert set(three_d['topics']) == {itf.MARKERS, itf.ROBOT_DESCRIPTION}
    assert three_d['layers']['urdf']['topic'] == itf.ROBOT_DESCRIPTION
