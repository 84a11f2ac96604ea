"""The planner's ROS parameters: one table for declarations, validation and the YAML files.

Each :class:`Spec` gives name, default, description, range or choices, whether it is
read-only and when a change applies. :func:`declare` declares them with
``ParameterDescriptor`` (ranges as ``FloatingPointRange``/``IntegerRange``);
:func:`validate` refuses bad values with a reason, as the parameter services report it.
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType

from i2c_ros.inference.rules import RULES
from i2c_ros.solver.constants import GATES, MODES


@dataclass(frozen=True)
class Spec:
    """One parameter: its default (which fixes its type), range or choices and meaning."""

    name: str
    default: object
    description: str
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    read_only: bool = False
    applies: str = 'at the next replan'

    @property
    def type(self) -> int:
        """The ROS parameter type of the default."""
        if isinstance(self.default, bool):
            return ParameterType.PARAMETER_BOOL
        if isinstance(self.default, int):
            return ParameterType.PARAMETER_INTEGER
        if isinstance(self.default, float):
            return ParameterType.PARAMETER_DOUBLE
        return ParameterType.PARAMETER_STRING

    def descriptor(self) -> ParameterDescriptor:
        """The descriptor shown by ``ros2 param describe``."""
        text = self.description
        if self.choices:
            text += f" One of: {', '.join(self.choices)}."
        text += ' Read-only.' if self.read_only else f' Applies {self.applies}.'
        d = ParameterDescriptor(name=self.name, type=self.type, description=text,
                                read_only=self.read_only)
        if self.low is not None and self.type == ParameterType.PARAMETER_DOUBLE:
            d.floating_point_range = [FloatingPointRange(
                from_value=float(self.low), to_value=float(self.high), step=0.0)]
        elif self.low is not None and self.type == ParameterType.PARAMETER_INTEGER:
            d.integer_range = [IntegerRange(from_value=int(self.low), to_value=int(self.high),
                                            step=1)]
        return d

    def check(self, value: object) -> str | None:
        """The reason ``value`` is refused, or ``None`` when it is acceptable."""
        if self.type == ParameterType.PARAMETER_DOUBLE and isinstance(value, int) \
                and not isinstance(value, bool):
            value = float(value)
        if type(value) is not type(self.default):
            return f'{self.name} must be a {type(self.default).__name__}'
        if self.choices and value not in self.choices:
            return f"{self.name} must be one of {', '.join(self.choices)}, got {value!r}"
        if self.low is not None and not self.low <= value <= self.high:
            return f'{self.name} must be in [{self.low}, {self.high}], got {value}'
        return None


PLANNER = (
    Spec('task', 'pendulum', 'The built-in task the planner controls.',
         choices=('pendulum', 'cartpole'), read_only=True),
    Spec('horizon', 0, 'Planning horizon in steps of the task dt; 0 means the task default. '
         'A change restarts the plan cold.', 0, 5000),
    Spec('replan_rate', 20.0, 'Replanning timer rate in Hz.', 0.5, 500.0),
    Spec('replan_trigger', 'timer', "What starts a replan: the timer at replan_rate, or "
         "'state': a new state, polled at 4 x replan_rate and replanned at most at "
         "replan_rate (starts at most a quarter period after the state).",
         choices=('timer', 'state')),
    Spec('iterations_per_replan', 10, 'EM iterations of each warm-started replan.', 1, 1000),
    Spec('warmup_iterations', 200, 'EM iterations of the cold solve made before the first '
         'command and after a solver failure or a state timeout.', 1, 10000),
    Spec('inference', 'cubature', 'Approximate inference rule (method section 3).',
         choices=tuple(RULES)),
    Spec('mode', 'expert', 'Joint prior during optimisation (method section 2).',
         choices=tuple(MODES)),
    Spec('gate', 'soft', 'Expert weight during optimisation: the chi-squared gate or the '
         'soft weight (method section 2).', choices=tuple(GATES)),
    Spec('certainty_equivalent', True, 'Plan without process noise (CE) instead of with '
         'the model noise (S).'),
    Spec('model_process_noise', 0.0, 'Process noise variance of the planning model in the '
         'S setting (times identity); 0 means the task default.', 0.0, 10.0),
    Spec('alpha', 0.0, 'Initial alpha (cost-to-likelihood scale); 0 means the task default. '
         'A change restarts the plan cold.', 0.0, 1e6),
    Spec('alpha_adaptive', True, 'Learn alpha by the M-step (method section 5).'),
    Spec('alpha_damping', 0.95, 'M-step damping c: the ratio of 1/alpha per iteration is '
         'clipped to [c, 2 - c]; 1 freezes alpha.', 0.0, 1.0),
    Spec('alpha_max', 1.0, 'Ceiling of the learned alpha; 0 means none. Near a solved task '
         'the M-step alone grows alpha without bound.', 0.0, 1e6),
    Spec('input_prior_cov', 0.0, 'Input prior variance for the cold start and the padded '
         'tail; 0 means the task default.', 0.0, 1e8),
    Spec('refresh_input_cov', True, 'Warm starts keep the previous means and gains but reset '
         'the conditional input covariance to the input prior, so that replans do not stiffen '
         'the plan over a run.'),
    Spec('gate_probability', 0.95, 'Probability p of the expert gate region, '
         'chi2_nx^-1(p) (method section 4).', 0.5, 0.9999),
    Spec('expert_execution', True, 'Commands from the expert controller; false: the '
         'time-varying linear-Gaussian controller.', applies='at the next replan'),
    Spec('plan_points', 101, 'Most points of a published plan (every k-th step is sent); '
         '0 sends every step.', 0, 100000, applies='at the next replan'),
    Spec('state_timeout', 0.5, 'Seconds without a state before commands go to zero effort.',
         0.01, 60.0, applies='at once'),
    Spec('max_state_age', 1.0, 'States stamped more than this many seconds before the '
         'receive time are refused.', 0.001, 60.0, applies='at once'),
)

BY_NAME = {s.name: s for s in PLANNER}


def declare(node, specs: Iterable[Spec] = PLANNER,
            overrides: Mapping[str, object] | None = None) -> dict[str, object]:
    """Declare ``specs`` on ``node``; returns their current values by name."""
    overrides = overrides or {}
    values = {}
    for spec in specs:
        default = overrides.get(spec.name, spec.default)
        param = node.declare_parameter(spec.name, default, spec.descriptor())
        values[spec.name] = param.value
    return values


def validate(changes: Mapping[str, object]) -> str | None:
    """The first reason a set of changes is refused, or ``None``."""
    for name, value in changes.items():
        spec = BY_NAME.get(name)
        if spec is None:
            continue
        if spec.read_only:
            return f'{name} is read-only'
        reason = spec.check(value)
        if reason:
            return reason
    return None
