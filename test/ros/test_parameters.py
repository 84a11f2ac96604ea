"""The planner's parameter declaration: every parameter has a typed value, and the node
reference says when a change applies as the node applies it.

The nodes are built in this process (no configure, no DDS traffic of their own).
"""
from __future__ import annotations

from collections.abc import Iterator

import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter

from i2c_ros.ros import parameter_help, parameters
from i2c_ros.wire import names

pytestmark = pytest.mark.ros


@pytest.fixture
def make_planner(ros) -> Iterator:
    """Build planner nodes with parameter overrides; destroyed at teardown."""
    from rclpy.executors import SingleThreadedExecutor

    from i2c_ros.ros.planner_node import PlannerNode

    made = []
    control = SingleThreadedExecutor(context=ros.context)

    def make(*overrides: Parameter) -> PlannerNode:
        node = PlannerNode(control, context=ros.context, parameter_overrides=list(overrides))
        made.append(node)
        return node

    try:
        yield make
    finally:
        for node in made:
            node.destroy_node()
        control.shutdown()


def test_joint_names_defaults_to_a_typed_empty_string_array(make_planner):
    node = make_planner()
    value = node.get_parameter(parameters.JOINT_NAMES)
    assert value.type_ == Parameter.Type.STRING_ARRAY and list(value.value) == []
    assert node.describe_parameter(parameters.JOINT_NAMES).type == \
        ParameterType.PARAMETER_STRING_ARRAY
    # what `ros2 param dump` and the recorder ask: every parameter answers with a value
    unset = [n for n, p in node._parameters.items() if p.type_ == Parameter.Type.NOT_SET]
    assert unset == []
    assert parameters.joint_names(value.value) is None  # the task's names


def test_joint_names_given_or_empty_in_a_parameter_file(make_planner):
    named = make_planner(Parameter(parameters.JOINT_NAMES, value=['hinge']))
    assert list(named.get_parameter(parameters.JOINT_NAMES).value) == ['hinge']
    assert parameters.joint_names(['hinge']) == ['hinge']
    # `joint_names: []` in a YAML file reaches rclpy unset; it gets the typed default
    empty = make_planner(Parameter(parameters.JOINT_NAMES))
    value = empty.get_parameter(parameters.JOINT_NAMES)
    assert value.type_ == Parameter.Type.STRING_ARRAY and list(value.value) == []


def test_state_timeouts_apply_at_the_next_replan_as_the_reference_says(make_planner):
    """A change through the parameter services waits for the next replan: the values the
    control side and the timeout check read stay until then."""
    node = make_planner()
    for name in ('state_timeout', 'max_state_age'):
        before = node._values[name]
        result = node.set_parameters([Parameter(name, Parameter.Type.DOUBLE, 7.5)])[0]
        assert result.successful
        assert node._values[name] == before
        assert node._pending[name] == 7.5
        shown = next(e for e in parameter_help.ENTRIES[names.PLANNER_NODE]() if e.name == name)
        assert shown.applies == 'at the next replan'


def test_both_nodes_take_a_diagnostics_period_of_about_one_hertz():
    for node in names.PLANNER_NODE, names.SIMULATOR_NODE:
        shown = next(e for e in parameter_help.ENTRIES[node]() if e.name == 'diagnostics_period')
        assert (shown.default, shown.applies) == ('1', 'read-only'), node
