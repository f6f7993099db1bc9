"""ROS 2 parameter files: the hardened reader refuses at the offending line, the writer round-trips."""

from __future__ import annotations

import re

import pytest

from pjm_control import param_spec
from pjm_control.errors import ParameterError
from pjm_control.param_file import (
    MAX_DEPTH,
    MAX_FILE_BYTES,
    MAX_ITEMS,
    MAX_QUOTE,
    MAX_STRING,
    limits_text,
    parse_ros_yaml,
    read_ros_yaml,
    to_ros_yaml,
)


def test_reader_refuses_duplicate_keys_aliases_and_depth_at_their_line():
    for text, words in [
        ('demo:\n  ros__parameters:\n    gain: 1.0\n    gain: 2.0\n',
         "f.yaml:4:5: duplicate key 'gain' (first on line 3)"),
        ('demo:\n  ros__parameters:\n    gain: &g 1.0\n', 'f.yaml:3:11: anchors and aliases'),
        ('demo: ' + '[' * 50, f'nested deeper than {MAX_DEPTH}'),
        ('demo:\n  ros__parameters:\n    1: 1.0\n', "key '1' is not a string"),
        ('demo:\n  ros__parameters:\n    gain: 9223372036854775808\n', 'outside int64'),
        ('demo: 1.0\n', 'f.yaml: expected "<node>: ros__parameters: {...}"'),
        ('- demo\n', 'f.yaml: expected a mapping of node names to ros__parameters'),
        ('demo: [\n', 'f.yaml:2:1: not valid YAML'),
    ]:
        with pytest.raises(ParameterError, match=re.escape(words)):
            parse_ros_yaml(text, source='f.yaml')
    assert parse_ros_yaml('demo:\n  ros__parameters:\n    gain: 9223372036854775807\n') == \
        {'demo': {'gain': 2 ** 63 - 1}}


def test_reader_takes_utf8_with_a_bom_and_refuses_what_is_not_a_file(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_bytes(b'\xef\xbb\xbfdemo:\n  ros__parameters:\n    gain: 2.0\n')
    assert read_ros_yaml(path) == {'demo': {'gain': 2.0}}
    with pytest.raises(ParameterError, match='not a regular file'):
        read_ros_yaml(tmp_path)
    with pytest.raises(ParameterError, match='cannot read parameter file'):
        read_ros_yaml(tmp_path / 'missing.yaml')
    path.write_bytes(b'#' * (MAX_FILE_BYTES + 1))
    with pytest.raises(ParameterError, match='KiB'):
        read_ros_yaml(path)
    path.write_bytes(b'\xff\xfed\x00')
    with pytest.raises(ParameterError, match='byte-order mark'):
        read_ros_yaml(path)
    path.write_bytes(b'demo:\n  x\x00\n')
    with pytest.raises(ParameterError, match=r'p\.yaml:2: a NUL byte'):
        read_ros_yaml(path)
    path.write_bytes(b'demo:\n\n  \xe9\n')
    with pytest.raises(ParameterError, match=r'p\.yaml:3: not UTF-8 text \(byte 0xe9\)'):
        read_ros_yaml(path)


def test_writer_round_trips_and_quotes_what_yaml_reads_as_booleans(tmp_path):
    sections = {'demo': {'axis': 'y', 'gains': [1.0, 2.0], 'names': [], 'on': True}}
    text = to_ros_yaml(sections)
    assert "axis: 'y'" in text and 'names' not in text  # rcl cannot type an empty list: left out
    path = tmp_path / 'p.yaml'
    path.write_text(text)
    assert read_ros_yaml(path) == {'demo': {'axis': 'y', 'gains': [1.0, 2.0], 'on': True}}


def test_limits_text_names_every_limit():
    text = limits_text()
    for value in (f'{MAX_FILE_BYTES // 1024} KiB', str(MAX_DEPTH), str(MAX_STRING), str(MAX_ITEMS), str(MAX_QUOTE)):
        assert value in text


def test_the_reader_is_still_importable_from_param_spec():
    """Callers written before the split import the reader and writer from param_spec."""
    assert param_spec.read_ros_yaml is read_ros_yaml
    assert param_spec.parse_ros_yaml is parse_ros_yaml
    assert param_spec.to_ros_yaml is to_ros_yaml
