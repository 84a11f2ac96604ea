"""The streaming reader: both writers, metadata, truncation and damage."""
from __future__ import annotations

from pathlib import Path

import pytest
from bagdata import Run

from i2c_ros.bag.reader import BagError, BagReader, normalize_topic, open_bag


def test_reads_both_writers_alike(run: Run, rosbags_bag: Path, mcap_bag: Path) -> None:
    a = list(open_bag(rosbags_bag).messages())
    b = list(open_bag(mcap_bag).messages())
    assert len(a) == len(b) == len(run.events)
    assert [m.log_time for m in a] == [e[0] for e in run.events]
    assert [m.key for m in a] == [m.key for m in b] == [e[1] for e in run.events]
    assert a[0].topic.startswith('/') and not b[0].topic.startswith('/')
    state = next(m for m in b if m.key == 'state').message
    assert list(state.name) == ['pendulum'] and len(state.position) == 1


def test_topic_filter_and_topics(rosbags_bag: Path, mcap_bag: Path) -> None:
    for bag in (rosbags_bag, mcap_bag):
        reader = open_bag(bag)
        states = list(reader.messages(topics=['/state']))
        assert states and {m.key for m in states} == {'state'}
        topics = {normalize_topic(k): v.schema_name for k, v in reader.topics().items()}
        assert topics['plan'] == 'trajectory_msgs/msg/JointTrajectory'


def test_metadata(mcap_bag: Path) -> None:
    reader = open_bag(mcap_bag)
    assert reader.read_metadata()['i2c_ros.planner_parameters']['task'] == 'pendulum'
    list(reader.messages())
    assert 'i2c_ros.planner_parameters' in reader.metadata


def test_truncated_file_yields_its_prefix(mcap_bag: Path, tmp_path: Path) -> None:
    data = mcap_bag.read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[: int(len(data) * 0.6)])
    warnings: list[str] = []
    reader = BagReader(cut, on_warning=warnings.append)
    messages = list(reader.messages())
    total = len(list(open_bag(mcap_bag).messages()))
    assert 0.4 * total < len(messages) < total
    assert reader.truncated and len(warnings) == 1 and 'cut short' in warnings[0]
    assert reader.read_metadata()['i2c_ros.planner_parameters']['mode'] == 'expert'
    assert 'state' in {normalize_topic(t) for t in reader.topics()}


@pytest.mark.parametrize('kind', ['missing', 'empty', 'text', 'magic-only', 'directory'])
def test_unreadable_inputs_raise_bag_error(kind: str, tmp_path: Path) -> None:
    path = tmp_path / 'x.mcap'
    if kind == 'empty':
        path.write_bytes(b'')
    elif kind == 'text':
        path.write_text('hello, not a bag\n' * 20)
    elif kind == 'magic-only':
        path.write_bytes(b'\x89MCAP0\r\n')
    elif kind == 'directory':
        path = tmp_path / 'emptydir'
        path.mkdir()
    with pytest.raises(BagError) as err:
        list(open_bag(path).messages())
    assert '\n' not in str(err.value)


def test_damaged_chunk_raises_bag_error(mcap_bag: Path, tmp_path: Path) -> None:
    data = bytearray(mcap_bag.read_bytes())
    for i in range(2000, 2300):
        data[i] ^= 0x5A
    bad = tmp_path / 'bad.mcap'
    bad.write_bytes(bytes(data))
    with pytest.raises(BagError, match='corrupt'):
        list(open_bag(bad).messages())
