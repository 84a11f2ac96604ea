"""The node reference's topic tables (docs/nodes.md) against the entities the nodes create.

The nodes are built in this process (the planner and the executor configured, the
simulator with ``publish_clock``), and their publishers, subscriptions and
``qos_overrides.*`` parameters are compared with :data:`i2c_ros.ros.parameter_help.TOPICS` and
:data:`i2c_ros.ros.qos.OVERRIDABLE`: a topic, a QoS or an override that the code and the
reference do not share fails here.
"""
from __future__ import annotations

from collections.abc import Iterator

import pytest
from rclpy.qos import QoSProfile

from i2c_ros.ros import parameter_help, qos
from i2c_ros.wire import names

pytestmark = pytest.mark.ros
STANDARD = {'/rosout', '/parameter_events'}


def _message_type(msg_type: type) -> str:
    return f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"


def _entities(*nodes) -> dict[tuple[str, str], tuple[str, object]]:
    """(resolved topic, entity) -> (message type, QoS profile) of ``nodes``."""
    found = {}
    for node in nodes:
        for kind, entities in ((qos.PUBLISHER, node.publishers),
                               (qos.SUBSCRIPTION, node.subscriptions)):
            for e in entities:
                if e.topic_name not in STANDARD:  # the first reader: the node's own, made
                    found.setdefault(  # before a recorder's reader of the same topic
                        (e.topic_name, kind), (_message_type(e.msg_type), e.qos_profile))
    return found


def _overrides(node) -> set[tuple[str, str]]:
    """The (topic, entity) pairs that ``node`` declares ``qos_overrides.*`` parameters for."""
    pairs = set()
    for name in node._parameters:
        if name.startswith('qos_overrides.'):
            topic, entity, _ = name[len('qos_overrides.'):].rsplit('.', 2)
            pairs.add((topic, entity))
    return pairs


@pytest.fixture
def nodes(ros, tmp_path) -> Iterator[dict[str, tuple]]:
    """The configured planner (with its control node), a simulator publishing /clock and the
    configured executor."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn
    from rclpy.parameter import Parameter

    from i2c_ros.ros.executor_node import ExecutorNode
    from i2c_ros.ros.planner_node import PlannerNode
    from i2c_ros.ros.simulator_node import SimulatorNode

    simulator = SimulatorNode(context=ros.context, parameter_overrides=[
        Parameter('bag_path', Parameter.Type.STRING, str(tmp_path / 'topics.mcap')),
        Parameter('publish_clock', Parameter.Type.BOOL, True)])
    control = SingleThreadedExecutor(context=ros.context)
    planner = PlannerNode(control, context=ros.context, parameter_overrides=[
        Parameter('warmup_iterations', Parameter.Type.INTEGER, 1)])
    try:
        assert planner.trigger_configure() == TransitionCallbackReturn.SUCCESS, \
            planner.configure_error
        assert planner.control is not None
        executor = ExecutorNode(context=ros.context)
        try:
            assert executor.trigger_configure() == TransitionCallbackReturn.SUCCESS, \
                executor.configure_error
            yield {names.PLANNER_NODE: (planner, planner.control.node),
                   names.SIMULATOR_NODE: (simulator,), names.EXECUTOR_NODE: (executor,)}
        finally:
            executor.on_shutdown(LifecycleState('test end', 0))
            executor.deferred.run()
            executor.destroy_node()
    finally:
        planner.on_shutdown(LifecycleState('test end', 0))
        planner.deferred_control.run()
        planner.deferred_planning.run()
        planner.destroy_node()
        control.shutdown()
        simulator.close()
        simulator.destroy_node()


def _check(node_name: str, own: tuple) -> None:
    resolve = own[0].resolve_topic_name
    entities = _entities(*own)
    documented = {}
    for topic in parameter_help.TOPICS[node_name]:
        if not topic.name.startswith('~'):
            documented[(resolve(topic.name), topic.entity)] = topic
    assert set(entities) <= set(documented), set(entities) - set(documented)
    for key, topic in documented.items():
        if key not in entities:
            assert topic.optional, f'{node_name} has no {key}'
            continue
        msg_type, profile = entities[key]
        if '/msg/' in topic.type:
            assert msg_type == topic.type, key
        assert isinstance(topic.qos, QoSProfile), key
        for policy in ('reliability', 'history', 'depth', 'durability'):
            assert getattr(profile, policy) == getattr(topic.qos, policy), (key, policy)


def test_the_topic_tables_name_every_topic_with_the_qos_it_has(nodes):
    for node_name, own in nodes.items():
        _check(node_name, own)


def test_exactly_the_topics_said_to_be_overridable_take_qos_overrides(nodes):
    for node_name, own in nodes.items():
        resolve = own[0].resolve_topic_name
        said = {(resolve(topic), entity) for topic, entity in qos.OVERRIDABLE[node_name]}
        assert _overrides(own[0]) == said, node_name
        assert (names.DIAGNOSTICS_TOPIC, qos.PUBLISHER) not in _overrides(own[0])
        table = parameter_help.topic_table(node_name)
        for topic in parameter_help.TOPICS[node_name]:
            row = next(r for r in table.splitlines()
                       if r.startswith(f'| `{topic.name}` | {topic.entity}'))
            assert ('| yes |' in row) == ((resolve(topic.name), topic.entity) in said), row


def test_the_check_finds_a_topic_the_reference_lacks(nodes, monkeypatch):
    planner = nodes[names.PLANNER_NODE]
    without = tuple(t for t in parameter_help.TOPICS[names.PLANNER_NODE]
                    if t.name != names.POLICY_TOPIC)
    monkeypatch.setitem(parameter_help.TOPICS, names.PLANNER_NODE, without)
    with pytest.raises(AssertionError):
        _check(names.PLANNER_NODE, planner)


def test_the_simulator_takes_the_newest_command_best_effort(nodes):
    """Best effort, keep last 1 (a reliable reader waits for retransmitted old commands);
    the planner still publishes reliable, which that reader matches."""
    simulator, = nodes[names.SIMULATOR_NODE]
    planner = nodes[names.PLANNER_NODE]
    command = simulator.resolve_topic_name(names.COMMAND_TOPIC)
    found = _entities(simulator)[(command, qos.SUBSCRIPTION)][1]
    assert (found.reliability.name, found.history.name, found.depth) == \
        ('BEST_EFFORT', 'KEEP_LAST', 1)
    published = _entities(*planner)[(command, qos.PUBLISHER)][1]
    assert published.reliability.name == 'RELIABLE'
