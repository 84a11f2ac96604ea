"""A node's own bag: its topics as raw bytes and its metadata records, into one MCAP file.

:class:`NodeRecorder` wraps :class:`i2c_ros.bag.writer.McapRecorder` for a running node:
it opens a new file (never overwriting one: ``run.mcap`` exists, ``run-1.mcap`` is used),
registers each topic with the QoS its publishers offer, records raw subscriptions (the CDR
bytes, nothing decoded; log time from the node clock or a given time source, publish time
from the message's header or the publisher's source time) and fetches another node's
parameters through its parameter services into a metadata record. Topics set with
:meth:`NodeRecorder.decimate` are recorded one message in ``every``
(:class:`~i2c_ros.bag.decimation.Decimation`). The simulator records its run with it
(:mod:`i2c_ros.ros.simulator_node`).
"""
from __future__ import annotations

import array
import json
from collections.abc import Callable, Mapping, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import GetParameters, ListParameters
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python
from rclpy.qos import QoSProfile
from rclpy.task import Future

from i2c_ros.bag.decimation import Decimation
from i2c_ros.bag.writer import McapRecorder
from i2c_ros.ros.qos import RECORDER_QOS


def json_value(value: Any) -> Any:
    """A parameter value as JSON-ready data (arrays and byte strings become lists)."""
    if isinstance(value, (array.array, tuple, list, np.ndarray)):
        return [json_value(v) for v in value]
    if isinstance(value, bytes):
        return list(value)
    return value


def unused_path(path_text: str) -> Path:
    """Return ``path_text`` with suffix ``.mcap``, numbered ``-1``, ``-2``... if it exists."""
    path = Path(path_text)
    if path.suffix != '.mcap':
        path = path.with_name(path.name + '.mcap')
    stem, n = path.with_suffix(''), 1
    while path.exists():
        path = stem.with_name(f'{stem.name}-{n}').with_suffix('.mcap')
        n += 1
    return path


class NodeRecorder:
    """Record topics of ``node`` into a new MCAP file at ``path_text`` (module docstring)."""

    def __init__(self, node: Node, path_text: str,
                 now: Callable[[], int] | None = None) -> None:
        self._node = node
        self._now = now or (lambda: node.get_clock().now().nanoseconds)
        self._parameter_clients: dict[str, tuple[Any, Any]] = {}
        self.decimation = Decimation()
        self.bag = McapRecorder(unused_path(path_text))

    @property
    def path(self) -> Path:
        """Return the file being written."""
        return self.bag.path

    @property
    def closed(self) -> bool:
        """Whether the bag has been finalised."""
        return self.bag.closed

    def add_topic(self, topic: str, msg_type: type,
                  fallback_qos: Sequence[QoSProfile] = ()) -> None:
        """Register ``topic`` (idempotent) with its publishers' QoS (else ``fallback_qos``)."""
        if not self.bag.has_topic(topic):
            offered = [i.qos_profile for i in self._node.get_publishers_info_by_topic(topic)]
            self.bag.add_topic(topic, msg_type, offered or list(fallback_qos))

    def decimate(self, topics: Sequence[str], every: int) -> None:
        """Record one message in ``every`` of ``topics`` (resolved in the node's namespace)."""
        self.decimation.set([self._node.resolve_topic_name(t) for t in topics], every)

    def record(self, topic: str, msg_type: type, data: bytes, info: Mapping[str, Any]) -> None:
        """Record one message of a raw subscription (``info``: rclpy's message info).

        A message that :meth:`decimate` leaves out is not recorded.
        """
        if self.bag.closed or not self.decimation.keep(topic):
            return
        self.add_topic(topic, msg_type)
        self.bag.write(topic, data, self._now(),
                       info.get('source_timestamp') or None,
                       info.get('publication_sequence_number') or 0)

    def subscribe(self, topics: Mapping[str, type], qos: QoSProfile = RECORDER_QOS) -> None:
        """Record each of ``topics`` (name -> message class) as received, raw."""
        for topic, msg_type in topics.items():
            resolved = self._node.resolve_topic_name(topic)
            self._node.create_subscription(msg_type, topic, partial(self._on_raw, resolved,
                                                                    msg_type), qos, raw=True)

    def _on_raw(self, topic: str, msg_type: type, data: bytes, info: dict[str, Any]) -> None:
        self.record(topic, msg_type, data, info)

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None,
              sequence: int = 0) -> None:
        """Write one serialised message on a registered topic (ignored once closed)."""
        if not self.bag.closed:
            self.bag.write(topic, data, log_time_ns, publish_time_ns, sequence=sequence)

    def add_metadata(self, name: str, record: Mapping[str, object]) -> None:
        """Write a metadata record (ignored once closed)."""
        if not self.bag.closed:
            self.bag.add_metadata(name, record)

    def fetch_parameters(self, node_name: str, record_name: str) -> bool:
        """Record every parameter of ``<node_name>`` (JSON texts) as ``record_name``.

        ``node_name`` is resolved in this node's namespace (``/robot1/planner_node``). An
        unset parameter (``joint_names`` without a value) is left out.

        Asks its parameter services without blocking; returns ``False`` (nothing asked yet)
        while the services are not discovered: call again later (the clients are kept).
        """
        if node_name not in self._parameter_clients:
            self._parameter_clients[node_name] = (
                self._node.create_client(ListParameters, f'{node_name}/list_parameters'),
                self._node.create_client(GetParameters, f'{node_name}/get_parameters'))
        lister, getter = self._parameter_clients[node_name]
        if not (lister.service_is_ready() and getter.service_is_ready()):
            return False

        record: dict[str, str] = {}
        queue: list[str] = []

        def got(future: Future, names: list[str]) -> None:
            values = future.result().values if future.result() else []
            if len(values) != len(names) and len(names) > 1:
                # rclpy answers nothing when one name is unset (joint_names): ask one at a
                # time (all at once would overflow the service's request queue)
                queue.extend(names)
            else:
                record.update({n: json.dumps(json_value(parameter_value_to_python(v)))
                               for n, v in zip(names, values, strict=False)
                               if v.type != ParameterType.PARAMETER_NOT_SET})
            if queue:
                ask([queue.pop(0)])
            elif record:
                self.add_metadata(record_name, dict(sorted(record.items())))

        def ask(names: list[str]) -> None:
            pending = getter.call_async(GetParameters.Request(names=names))
            done: Callable[[Future], None] = partial(got, names=names)
            pending.add_done_callback(done)

        def typed(future: Future, names: list[str]) -> None:
            types = list(future.result().types) if future.result() else []
            valued = [n for n, t in zip(names, types, strict=False)
                      if t != ParameterType.PARAMETER_NOT_SET]
            if valued:
                pending = getter.call_async(GetParameters.Request(names=valued))
                done: Callable[[Future], None] = partial(got, names=valued)
                pending.add_done_callback(done)

        def listed(future: Future) -> None:
            names = list(future.result().result.names) if future.result() else []
            if names:
                ask(names)

        lister.call_async(ListParameters.Request()).add_done_callback(listed)
        return True

    def message_counts(self) -> dict[str, int]:
        """Messages recorded so far, by topic."""
        return self.bag.message_counts()

    def flush_if_due(self) -> None:
        """Write out the chunk in progress if the flush interval has passed."""
        self.bag.flush_if_due()

    def close(self, summary_record: str, summary: Mapping[str, Any]) -> None:
        """Write ``summary`` (JSON texts) as the record ``summary_record`` and finalise.

        With decimated topics the record also holds ``received``: the messages of each
        decimated topic received, recorded or not.
        """
        if not self.bag.closed:
            if self.decimation.received:
                summary = {**summary, 'received': dict(self.decimation.received)}
            self.bag.add_metadata(summary_record, {k: json.dumps(v) for k, v in summary.items()})
            self.bag.close()


__all__ = ['NodeRecorder', 'json_value', 'unused_path']
