"""The MCAP bag writer: round trip through the mcap library and rosbags, crash safety, threads.

Messages are serialised with :func:`i2c_ros.ros.serialization.serialize` (rclpy)."""
from __future__ import annotations

import json
import shutil
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from ruamel.yaml import YAML
from sensor_msgs.msg import JointState

from i2c_ros import tasks
from i2c_ros.bag import rosbag2, schemas
from i2c_ros.bag.writer import McapRecorder
from i2c_ros.ros.conversions import (
    command_to_msg,
    covariance_to_msg,
    diagnostics_to_msg,
    plan_to_msg,
    state_to_msg,
)
from i2c_ros.ros.serialization import serialize

T0 = 1_700_000_000_000_000_000
TOPICS = {
    '/state': 'sensor_msgs/msg/JointState',
    '/command': 'sensor_msgs/msg/JointState',
    '/command_covariance': 'std_msgs/msg/Float64MultiArray',
    '/plan': 'trajectory_msgs/msg/JointTrajectory',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
}
COUNTS = {'/state': 40, '/command': 25, '/command_covariance': 25, '/plan': 7,
          '/diagnostics': 5}


def _message(topic: str, i: int):
    task = tasks.pendulum()
    stamp = T0 + i * 50_000_000
    if topic == '/state':
        return state_to_msg(task, np.array([np.pi - 0.01 * i, -0.5 * i]), stamp)
    if topic == '/command':
        return command_to_msg(task, np.array([0.1 * i - 1.0]), stamp)
    if topic == '/command_covariance':
        return covariance_to_msg(np.array([[1.0 + i]]))
    if topic == '/plan':
        states = np.stack([np.linspace(np.pi, 0.0, 4), np.full(4, float(i))], axis=1)
        return plan_to_msg(task, states, np.full((3, 1), 0.25 * i), stamp, frame_id=f'f{i}')
    return diagnostics_to_msg('simulator', 'i2c_ros/pendulum', 'WARN', f'status {i}',
                              {'steps': i, 'rate': 20.0}, stamp)


def _log_time(topic: str, i: int) -> int:
    return T0 + i * 50_000_000 + 1_000 + list(TOPICS).index(topic)


def _write_bag(path: Path) -> McapRecorder:
    reliable = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
    best_effort = {'history': 'keep_last', 'depth': 5, 'reliability': 'best_effort',
                   'durability': 'volatile'}
    recorder = McapRecorder(path)
    for topic, type_name in TOPICS.items():
        recorder.add_topic(topic, type_name,
                           [best_effort] if topic == '/diagnostics' else [reliable])
    recorder.add_metadata('i2c_ros.test', {'answer': json.dumps(42)})
    for i in range(max(COUNTS.values())):
        for topic in TOPICS:
            if i < COUNTS[topic]:
                recorder.write(topic, serialize(_message(topic, i)), _log_time(topic, i),
                               publish_time_ns=T0 - 1)
    return recorder


def _expected_publish_time(topic: str, i: int) -> int:
    return T0 - 1 if topic == '/command_covariance' else T0 + i * 50_000_000


def _fields(topic: str, msg) -> tuple:
    """The values the test compares, from an rclpy, mcap_ros2 or rosbags message."""
    if topic in ('/state', '/command'):
        return (msg.header.stamp.sec, msg.header.stamp.nanosec, list(msg.name),
                [float(v) for v in msg.position], [float(v) for v in msg.velocity],
                [float(v) for v in msg.effort])
    if topic == '/command_covariance':
        return ([(d.label, d.size, d.stride) for d in msg.layout.dim],
                [float(v) for v in msg.data])
    if topic == '/plan':
        return (msg.header.frame_id, list(msg.joint_names),
                [([float(v) for v in p.positions], [float(v) for v in p.velocities],
                  [float(v) for v in p.effort], p.time_from_start.sec,
                  p.time_from_start.nanosec) for p in msg.points])
    return [(int.from_bytes(bytes(s.level), 'little') if isinstance(s.level, bytes)
             else int(s.level), s.name, s.message, s.hardware_id,
             [(kv.key, kv.value) for kv in s.values]) for s in msg.status]


def test_round_trip_mcap_and_rosbags(tmp_path: Path) -> None:
    path = tmp_path / 'round_trip.mcap'
    recorder = _write_bag(path)
    assert recorder.message_counts() == COUNTS
    recorder.close()
    recorder.close()
    expected = {t: [_fields(t, _message(t, i)) for i in range(n)] for t, n in COUNTS.items()}

    # The mcap library with the mcap_ros2 decoder (what Foxglove-style tools use).
    with open(path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.chunk_count >= 1
        by_topic = {c.topic: c for c in summary.channels.values()}
        assert set(by_topic) == set(TOPICS)
        for topic, channel in by_topic.items():
            schema = summary.schemas[channel.schema_id]
            assert channel.message_encoding == 'cdr'
            assert (schema.name, schema.encoding) == (TOPICS[topic], 'ros2msg')
            assert summary.statistics.channel_message_counts[channel.id] == COUNTS[topic]
            assert channel.metadata['topic_type_hash'].startswith('RIHS01_')
        got: dict[str, list] = {t: [] for t in TOPICS}
        for _schema, channel, message, decoded in reader.iter_decoded_messages(
                log_time_order=False):
            i = len(got[channel.topic])
            assert message.log_time == _log_time(channel.topic, i)
            assert message.publish_time == _expected_publish_time(channel.topic, i)
            got[channel.topic].append(_fields(channel.topic, decoded))
        assert got == expected
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert json.loads(meta['i2c_ros.test']['answer']) == 42

    # The rosbag2 metadata record, as `ros2 bag info` reads it.
    bag_meta = YAML(typ='safe').load(meta['rosbag2']['serialized_metadata'])
    assert bag_meta['version'] == 9 and bag_meta['storage_identifier'] == 'mcap'
    assert bag_meta['message_count'] == sum(COUNTS.values())
    assert bag_meta['relative_file_paths'] == ['round_trip.mcap']
    assert bag_meta['starting_time']['nanoseconds_since_epoch'] == _log_time('/state', 0)
    info = {t['topic_metadata']['name']: t for t in bag_meta['topics_with_message_count']}
    assert {name: t['message_count'] for name, t in info.items()} == COUNTS
    state_qos = info['/state']['topic_metadata']['offered_qos_profiles'][0]
    assert (state_qos['history'], state_qos['depth'], state_qos['reliability'],
            state_qos['durability']) == ('keep_last', 10, 'reliable', 'volatile')
    assert state_qos['deadline'] == {'sec': 0, 'nsec': 0}  # rclpy's default: unspecified
    diag_qos = info['/diagnostics']['topic_metadata']['offered_qos_profiles'][0]
    assert diag_qos['lifespan'] == {'sec': 9223372036, 'nsec': 854775807}

    # rosbags (AnyReader builds its types from the schemas in the file).
    with AnyReader([path]) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert {t: c.msgcount for t, c in conns.items()} == COUNTS
        assert {t: c.msgtype for t, c in conns.items()} == TOPICS
        qos = conns['/diagnostics'].ext.offered_qos_profiles[0]
        assert (qos.reliability.name, qos.depth) == ('BEST_EFFORT', 5)
        assert conns['/state'].ext.offered_qos_profiles[0].reliability.name == 'RELIABLE'
        got = {t: [] for t in TOPICS}
        for conn, timestamp, raw in reader.messages():
            assert timestamp == _log_time(conn.topic, len(got[conn.topic]))
            got[conn.topic].append(_fields(conn.topic, reader.deserialize(raw, conn.msgtype)))
        assert got == expected
        # The definitions in the file hash to the hashes in the channel metadata.
        with open(path, 'rb') as f:
            channels = make_reader(f).get_summary().channels.values()
        for channel in channels:
            assert (reader.typestore.hash_rihs01(TOPICS[channel.topic])
                    == channel.metadata['topic_type_hash'])


def test_schema_text_has_rosbag2_layout() -> None:
    text = schemas.message_definition('diagnostic_msgs/msg/DiagnosticArray')
    sep = '\n' + '=' * 80 + '\n'
    parts = text.split(sep)
    names = [p.split('\n', 1)[0] for p in parts[1:]]
    assert names == ['MSG: diagnostic_msgs/DiagnosticStatus', 'MSG: diagnostic_msgs/KeyValue',
                     'MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time']
    assert 'DiagnosticStatus[] status' in parts[0]
    assert 'byte ERROR=2' in parts[1]
    # Same hash as the Jazzy type store computes from its own definitions.
    store = get_typestore(Stores.ROS2_JAZZY)
    for name in TOPICS.values():
        assert schemas.type_hash(name) == store.hash_rihs01(name)
    with pytest.raises(schemas.DefinitionNotFoundError):
        schemas.message_definition('std_msgs/msg/NoSuchType')


def test_serialize_is_exact_cdr() -> None:
    store = get_typestore(Stores.ROS2_JAZZY)
    for topic, type_name in TOPICS.items():
        for i in (0, 3):
            msg = _message(topic, i)
            data = serialize(msg)
            assert deserialize_message(data, type(msg)) == msg
            again = store.serialize_cdr(store.deserialize_cdr(data, type_name), type_name)
            assert len(data) == len(again)
    assert serialize(JointState()) == bytes(store.serialize_cdr(
        store.deserialize_cdr(serialize(JointState()), 'sensor_msgs/msg/JointState'),
        'sensor_msgs/msg/JointState'))


def test_unflushed_chunk_is_all_a_kill_loses(tmp_path: Path, mcap_prefix) -> None:
    path = tmp_path / 'live.mcap'
    recorder = McapRecorder(path, flush_interval=0.2)
    recorder.add_topic('/state', JointState)
    recorder.add_metadata('i2c_ros.simulator_parameters', {'task': '"pendulum"'})
    for i in range(50):
        recorder.write('/state', serialize(_message('/state', i)), _log_time('/state', i))
    time.sleep(0.25)
    recorder.write('/state', serialize(_message('/state', 50)), _log_time('/state', 50))
    for i in range(51, 61):
        recorder.write('/state', serialize(_message('/state', i)), _log_time('/state', i))

    snapshot = tmp_path / 'snapshot.mcap'  # the file as a SIGKILL would leave it
    shutil.copyfile(path, snapshot)
    messages, metadata, complete = mcap_prefix(snapshot)
    assert not complete
    assert [m.log_time for _, m, _ in messages] == [_log_time('/state', i) for i in range(51)]
    assert [d.velocity[0] for _, _, d in messages] == [-0.5 * i for i in range(51)]
    assert metadata['i2c_ros.simulator_parameters'] == {'task': '"pendulum"'}

    recorder.close()
    messages, metadata, complete = mcap_prefix(path)
    assert complete and len(messages) == 61 and 'rosbag2' in metadata
    with pytest.raises(ValueError):
        recorder.write('/state', b'', 0)


def test_concurrent_writers(tmp_path: Path) -> None:
    path = tmp_path / 'threads.mcap'
    recorder = McapRecorder(path, chunk_size=4096, compression='lz4', flush_interval=0.01)
    topics = [f'/t{k}' for k in range(4)]
    for topic in topics:
        recorder.add_topic(topic, 'sensor_msgs/msg/JointState')
    data = serialize(_message('/state', 1))

    def writer(topic: str) -> None:
        for i in range(300):
            recorder.write(topic, data, T0 + i, sequence=i)

    threads = [threading.Thread(target=writer, args=(t,)) for t in topics]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    recorder.close()
    with open(path, 'rb') as f:
        reader = make_reader(f, validate_crcs=True)
        counts = {t: 0 for t in topics}
        sequences: dict[str, list[int]] = {t: [] for t in topics}
        for _schema, channel, message in reader.iter_messages(log_time_order=False):
            counts[channel.topic] += 1
            sequences[channel.topic].append(message.sequence)
        stats = reader.get_summary().statistics
    assert counts == {t: 300 for t in topics}
    assert all(s == list(range(300)) for s in sequences.values())
    assert stats.message_count == 1200 and stats.chunk_count > 1


def test_yaml_and_names() -> None:
    assert schemas.ros_type_name(JointState) == 'sensor_msgs/msg/JointState'
    assert schemas.ros_type_name(JointState()) == 'sensor_msgs/msg/JointState'
    dumped = rosbag2.yaml_dump({'a': [], 'b': {'c': [1, {'d': 'x y'}]}, 'e': None, 'f': 'true'})
    assert YAML(typ='safe').load(dumped) == {'a': [], 'b': {'c': [1, {'d': 'x y'}]},
                                              'e': None, 'f': 'true'}
    with pytest.raises(ValueError):
        McapRecorder(Path('/nonexistent-dir-never') / 'x.mcap', compression='bz2')
