"""The solver's and the receding-horizon planner's options: one typed source (ROS-free).

Two frozen dataclasses. :class:`SolverOptions` holds the settings of the i2c method that
:class:`~i2c_ros.solver.i2c.I2C` takes (method sections 2-6);
:class:`PlannerOptions` holds the receding-horizon planner's own settings (warm starts and
replans, section 5) and a ``solver`` section, the :class:`SolverOptions` it passes whole to
``I2C``. Two objects, because the solver runs without the planner (``i2c-ros solve``, the
evaluation); one section inside the other, because the planner owns exactly one solver.
Names are unique across both, so the flat front ends (ROS parameters, the YAML files, the
CLI flags) address each option by one name: :data:`OPTIONS`.

Each field's default is the one place that default lives; its metadata (an :class:`Option`)
gives the range or choices, the description, what its zero value stands for, whether a
change restarts the plan cold, whether it is read-only and when a change applies. The ROS
parameter descriptors (:mod:`i2c_ros.ros.parameters`), the ``i2c-ros solve`` flags,
:class:`~i2c_ros.solver.i2c.I2C` and
:class:`~i2c_ros.planner.receding_horizon.RecedingHorizon` are generated from or validated by it.
Constructing an options object validates it: :class:`OptionsError` carries one readable
reason per bad value (an int given for a float is accepted and converted, a bool is never
an int), and the checks between two options are made there too. Front ends carry scalars
only, so an option's zero value (``0``; ``'off'`` for a choice) may stand for
:data:`TASK_DEFAULT` (``alpha``, ``input_prior_cov``, ``horizon``, ``model_process_noise``)
or :data:`NONE` (``alpha_max``, ``covariance_control``): :attr:`Option.zero` says which, and
:meth:`Option.resolve` (:meth:`SolverOptions.resolved`) gives what a value stands for to
whoever reads it.

``alpha_max`` has one default, 1.0, offline and in the node. In a receding horizon the
M-step grows alpha geometrically near a solved task, so the node needs the ceiling
(docs/design.md, "Alpha in a receding horizon", also for the offline runs, which stay far
below it).
"""
from __future__ import annotations

import dataclasses
import numbers
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, TypeVar, cast

from i2c_ros.inference.rules import RULES
from i2c_ros.solver.constants import (
    EXECUTION_GATES,
    GATES,
    INPUT_BOUNDS,
    MODES,
    OPT_SCHEDULES,
    SCHEDULES,
)

Scalar = bool | int | float | str
T = TypeVar('T', bool, int, float, str)
_META = 'i2c_ros.option'

_KINDS = {bool: 'true or false', int: 'an integer', float: 'a number', str: 'a string'}
TASK_DEFAULT = 'the task default'
"""What an option's zero value may stand for: the task's own value of that setting."""
NONE = 'none'
"""What an option's zero value may stand for: no value at all (no ceiling, no control)."""


@dataclass(frozen=True)
class Option:
    """One option: name, default (which fixes its type), range or choices and meaning.

    ``cold``: a change restarts the receding-horizon plan cold. ``applies``: when a change
    takes effect in the planner node. ``zero``: what the zero value (:attr:`zero_value`)
    stands for, :data:`TASK_DEFAULT` or :data:`NONE`; ``None`` where it is a value like any
    other. The description says the same in words ("0 means the task default").
    """

    name: str
    default: Scalar
    description: str
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    cold: bool = False
    read_only: bool = False
    applies: str = 'at the next replan'
    zero: str | None = None

    def __post_init__(self) -> None:
        if self.zero is not None and (self.zero not in (TASK_DEFAULT, NONE)
                                      or self.kind is bool
                                      or (self.kind is str and 'off' not in self.choices)):
            raise ValueError(f'option {self.name}: zero must be {TASK_DEFAULT!r} or {NONE!r}, '
                             f"on a number or a choice with 'off', got {self.zero!r}")

    @property
    def kind(self) -> type:
        """``bool``, ``int``, ``float`` or ``str``: the type of the default."""
        return type(self.default)

    @property
    def zero_value(self) -> Scalar:
        """The value :attr:`zero` gives a meaning: ``0`` for a number, ``'off'`` for a choice."""
        return 'off' if self.kind is str else cast(Scalar, self.kind())

    def resolve(self, value: Any, task_default: Any = None, none: Any = None) -> Any:
        """What ``value`` of this option stands for, as :attr:`zero` says.

        ``value`` itself, or for the zero value (where :attr:`zero` is set) ``task_default``
        (:data:`TASK_DEFAULT`) or ``none`` (:data:`NONE`): the reader passes what the task's
        default and "none" are where it reads the option.
        """
        if self.zero is None or value != self.zero_value:
            return value
        return task_default if self.zero == TASK_DEFAULT else none

    def coerce(self, value: object) -> object:
        """``value`` with a number given for a float converted to ``float``."""
        if self.kind is float and isinstance(value, numbers.Real) \
                and not isinstance(value, bool):
            return float(value)
        if self.kind is int and isinstance(value, numbers.Integral) \
                and not isinstance(value, bool):
            return int(value)
        return value

    def check(self, value: object) -> str | None:
        """The reason ``value`` is refused, or ``None`` when it is acceptable."""
        value = self.coerce(value)
        if type(value) is not self.kind:
            return f'{self.name} must be {_KINDS[self.kind]}, got {value!r}'
        if self.choices and value not in self.choices:
            return f"{self.name} must be one of {', '.join(self.choices)}, got {value!r}"
        if self.low is not None and self.high is not None \
                and not self.low <= cast(float, value) <= self.high:
            return f'{self.name} must be in [{self.low}, {self.high}], got {value}'
        return None

    def help(self) -> str:
        """The description with the choices and, for a cold option, the restart."""
        text = self.description
        if self.choices:
            text += f" One of: {', '.join(self.choices)}."
        if self.cold:
            text += ' A change restarts the plan cold.'
        return text


def option(default: T, description: str, *, low: float | None = None,
           high: float | None = None, choices: Iterable[str] = (), cold: bool = False,
           read_only: bool = False, applies: str = 'at the next replan',
           zero: str | None = None) -> T:
    """A dataclass field with its default and :class:`Option` metadata."""
    meta = {'description': description, 'low': low, 'high': high,
            'choices': tuple(choices), 'cold': cold, 'read_only': read_only,
            'applies': applies, 'zero': zero}
    return field(default=default, metadata={_META: meta})


def options_of(cls: type) -> tuple[Option, ...]:
    """The :class:`Option` of each field of an options dataclass, in field order."""
    return tuple(Option(f.name, cast(Scalar, f.default), **f.metadata[_META])
                 for f in dataclasses.fields(cls) if _META in f.metadata)


class OptionsError(ValueError):
    """Options refused; ``reasons`` maps each bad name to one readable reason."""

    def __init__(self, reasons: Mapping[str, str]) -> None:
        self.reasons = dict(reasons)
        super().__init__('; '.join(self.reasons.values()))


def check(values: Mapping[str, object], known: Mapping[str, Option] | None = None
          ) -> dict[str, str]:
    """One reason per bad value of ``values`` (name -> reason); empty when all are good.

    Names not in ``known`` (default :data:`OPTIONS`) are refused as unknown.
    """
    table = OPTIONS if known is None else known
    reasons = {}
    for name, value in values.items():
        opt = table.get(name)
        reason = f'unknown option {name!r}' if opt is None else opt.check(value)
        if reason:
            reasons[name] = reason
    return reasons


def _validate(obj: object, cls: type) -> None:
    """Validate a new options object's fields and convert numbers given for floats."""
    table = {o.name: o for o in options_of(cls)}
    values = {name: getattr(obj, name) for name in table}
    reasons = check(values, table)
    if reasons:
        raise OptionsError(reasons)
    for name, value in values.items():
        object.__setattr__(obj, name, table[name].coerce(value))


@dataclass(frozen=True)
class SolverOptions:
    """The i2c solver's options (method sections 2-6), the ones ``I2C`` takes."""

    inference: str = option('cubature', 'Approximate inference rule (method section 3).',
                            choices=RULES)
    mode: str = option('expert', 'Joint prior during optimisation (method section 2).',
                       choices=MODES)
    gate: str = option('soft', 'Expert weight during optimisation: the chi-squared gate or '
                       'the soft weight (method section 2).', choices=GATES)
    gate_probability: float = option(0.95, 'Probability p of the expert gate region, '
                                     'chi2_nx^-1(p) (method section 4).', low=0.5, high=0.9999)
    certainty_equivalent: bool = option(True, 'Plan without process noise (CE) instead of '
                                        'with the model noise (S).')
    alpha: float = option(0.0, 'Initial alpha (cost-to-likelihood scale); 0 means the task '
                          'default (method section 7).', low=0.0, high=1e6, cold=True,
                          zero=TASK_DEFAULT)
    alpha_adaptive: bool = option(True, 'Learn alpha by the M-step (method section 5).')
    alpha_damping: float = option(0.95, 'M-step damping c: the ratio of 1/alpha per '
                                  'iteration is clipped to [c, 2 - c]; 1 freezes alpha '
                                  '(method section 5).', low=0.0, high=1.0)
    alpha_max: float = option(1.0, 'Ceiling of the learned alpha; 0 means none. Near a '
                              'solved task the M-step alone grows alpha without bound.',
                              low=0.0, high=1e6, zero=NONE)
    input_prior_cov: float = option(0.0, 'Input prior variance for the cold start and the '
                                    'padded tail; 0 means the task default.', low=0.0,
                                    high=1e8, cold=True, zero=TASK_DEFAULT)
    smooth_terminal: bool = option(True, "Smooth from the terminal cost; false is the "
                                   "ablation of the research code's smoother, which never "
                                   "sees it (method section 2, step 4).")
    covariance_control: str = option('off', 'Covariance control towards the task\'s target '
                                     'terminal distribution (method section 6): anneal '
                                     '(beta = 1 / iteration) or exact (beta = 0).',
                                     choices=('off', *SCHEDULES), zero=NONE)
    schedule: str = option('best', 'Optimisation schedule of a cold expert-mode solve '
                           '(docs/results/claim.md): expert (expert mode from the first '
                           'iteration), open_loop_first (open_loop_iterations open-loop '
                           'iterations, then expert mode warm-started from them), tempered '
                           '(expert mode from the input prior variance times '
                           'tempered_prior_scale) or best (all three, each with the full '
                           'budget; the one whose policy costs least on the noise-free '
                           'model is kept).',
                           choices=OPT_SCHEDULES)
    open_loop_iterations: int = option(30, 'Open-loop (FF) iterations before the expert '
                                       'mode takes over in the open_loop_first schedule '
                                       '(at most the budget minus one).', low=1, high=10000)
    tempered_prior_scale: float = option(4.0, 'Factor on the input prior variance of the '
                                         'tempered schedule.', low=1.0, high=1e4)
    execution_gate: str = option('induced', 'Region of the expert gate at run time: '
                                 'posterior (the posterior state marginal, the paper) or '
                                 'induced (the state distribution the policy induces on '
                                 'the plant under its process noise, propagated by '
                                 'cubature, plus the posterior covariance; '
                                 'i2c_ros/solver/induced.py).', choices=EXECUTION_GATES)
    gate_per_trajectory: bool = option(True, 'Read the gate probability p as the '
                                       'probability for a whole trajectory to stay inside '
                                       '(per step 1 - (1 - p) / H, the union bound) instead '
                                       'of per step.')
    # Input bounds: how [u_min, u_max] enter the inference (docs/method.md section 11).
    input_bounds: str = option('off', 'How the input bounds enter the inference (docs/method.md, '
                               '"Input bounds"): clip (saturation inside the dynamics '
                               'only), clamp (and the controller clamped at read-out, zero '
                               'gains on clamped inputs), nuv (a box prior on the inputs '
                               're-estimated from the posterior each iteration, then clamped), '
                               'squash (inference on v, u = squash(v) inside the bounds), '
                               'active (the box prior only on inputs on or past a bound, '
                               'then clamped) or smooth (as squash with a clip that is the '
                               'identity inside the margins); off means the task default.',
                               choices=('off', *INPUT_BOUNDS), cold=True, zero=TASK_DEFAULT)
    nuv_weight: float = option(100.0, 'Slope of the nuv (and active) box prior: its '
                               'penalty per unit of input beyond a bound is nuv_weight / '
                               '(u_max - u_min) in units of the cost J (method "Input '
                               'bounds").', low=1e-6, high=1e12, cold=True)
    smooth_margin: float = option(0.05, 'Margin of the smooth input bounds as a fraction of '
                                  'u_max - u_min: the map is the identity inside the bounds '
                                  'moved in by it and saturates smoothly across it (method '
                                  '"Input bounds").', low=1e-4, high=0.5, cold=True)

    def __post_init__(self) -> None:
        _validate(self, SolverOptions)
        if self.covariance_control != 'off' and not self.smooth_terminal:
            raise OptionsError({'smooth_terminal': 'smooth_terminal=False applies to the '
                                'terminal cost, not to covariance_control'})

    @classmethod
    def from_mapping(cls, values: Mapping[str, object]) -> SolverOptions:
        """Options from flat ``values`` (defaults for the rest); unknown names are refused."""
        return cls().updated(values)

    def updated(self, changes: Mapping[str, object]) -> SolverOptions:
        """A copy with ``changes`` applied (validated: :class:`OptionsError`, unknown names too)."""
        reasons = check(changes, _SOLVER_TABLE)
        if reasons:
            raise OptionsError(reasons)
        return dataclasses.replace(self, **cast(dict[str, Any], dict(changes)))

    def resolved(self, name: str, task_default: Any = None, none: Any = None) -> Any:
        """What option ``name`` stands for here (:meth:`Option.resolve` of its declaration)."""
        return _SOLVER_TABLE[name].resolve(getattr(self, name), task_default, none)

    def values(self) -> dict[str, Scalar]:
        """Every option by name."""
        return {o.name: getattr(self, o.name) for o in options_of(SolverOptions)}


@dataclass(frozen=True)
class PlannerOptions:
    """The receding-horizon planner's options and its solver's (method section 5)."""

    horizon: int = option(0, 'Planning horizon in steps of the task dt; 0 means the task '
                          'default.', low=0, high=5000, cold=True,
                          zero=TASK_DEFAULT)
    iterations_per_replan: int = option(10, 'EM iterations of each warm-started replan.',
                                        low=1, high=1000)
    warmup_iterations: int = option(200, 'EM iterations of the cold solve made before the '
                                    'first command and after a solver failure or a state '
                                    'timeout.', low=1, high=10000)
    model_process_noise: float = option(0.0, 'Process noise variance of the planning model '
                                        'in the S setting (times identity); 0 means the '
                                        'task default.', low=0.0, high=10.0, cold=True,
                                        zero=TASK_DEFAULT)
    refresh_input_cov: bool = option(True, 'Warm starts keep the previous means and gains '
                                     'but reset the conditional input covariance to the '
                                     'input prior, so that replans do not stiffen the plan '
                                     'over a run.')
    expert_execution: bool = option(True, 'Commands from the expert controller; false: the '
                                    'time-varying linear-Gaussian controller.')
    predict_ahead: bool = option(False, 'Warm replans solve from the state one step ahead '
                                 '(the received state moved by the command the current '
                                 'plan gives it, on the model) and start at the next '
                                 'state: the plan a replan makes serves from the state '
                                 'after the one it was solved from.')
    solver: SolverOptions = field(default_factory=SolverOptions)

    def __post_init__(self) -> None:
        if not isinstance(self.solver, SolverOptions):
            raise OptionsError({'solver': 'solver must be a SolverOptions'})
        _validate(self, PlannerOptions)

    @classmethod
    def from_mapping(cls, values: Mapping[str, object]) -> PlannerOptions:
        """Options from flat ``values`` (defaults for the rest); unknown names are refused."""
        return PlannerOptions().updated(values)

    def updated(self, changes: Mapping[str, object], ignore_unknown: bool = False
                ) -> PlannerOptions:
        """A copy with the flat ``changes`` applied (validated; :class:`OptionsError`).

        With ``ignore_unknown`` names that are not options are skipped: ``changes`` may be a
        node's or a config file's whole parameter set (``task``, ``replan_rate``, ...).
        """
        if ignore_unknown:
            changes = {k: v for k, v in changes.items() if k in OPTIONS}
        reasons = check(changes)
        if reasons:
            raise OptionsError(reasons)
        solver: dict[str, Any] = {k: v for k, v in changes.items() if k in _SOLVER_NAMES}
        own: dict[str, Any] = {k: v for k, v in changes.items() if k not in _SOLVER_NAMES}
        return dataclasses.replace(self, solver=dataclasses.replace(self.solver, **solver),
                                   **own)

    def values(self) -> dict[str, Scalar]:
        """Every option (the planner's and its solver's) by name."""
        own = {o.name: getattr(self, o.name) for o in options_of(PlannerOptions)}
        return {**own, **self.solver.values()}

    def resolved(self, name: str, task_default: Any = None, none: Any = None) -> Any:
        """What the planner's own option ``name`` stands for (:meth:`Option.resolve`)."""
        return _PLANNER_TABLE[name].resolve(getattr(self, name), task_default, none)

    def cold_changes(self, other: PlannerOptions) -> tuple[str, ...]:
        """Names of the cold options (:attr:`Option.cold`) whose values differ in ``other``."""
        mine, theirs = self.values(), other.values()
        return tuple(name for name in COLD_OPTIONS if mine[name] != theirs[name])


SOLVER_OPTIONS = options_of(SolverOptions)
PLANNER_OPTIONS = options_of(PlannerOptions) + SOLVER_OPTIONS
OPTIONS: dict[str, Option] = {o.name: o for o in PLANNER_OPTIONS}
"""Every solver and planner option by its (flat, unique) name."""
COLD_OPTIONS = tuple(o.name for o in PLANNER_OPTIONS if o.cold)
_SOLVER_TABLE = {o.name: o for o in SOLVER_OPTIONS}
_PLANNER_TABLE = {o.name: o for o in options_of(PlannerOptions)}
_SOLVER_NAMES = frozenset(_SOLVER_TABLE)
SOLVER_DEFAULTS = SolverOptions()
"""The solver's defaults, what ``I2C(task)`` solves with."""

__all__ = ['COLD_OPTIONS', 'NONE', 'OPTIONS', 'Option', 'OptionsError', 'PLANNER_OPTIONS',
           'PlannerOptions', 'SOLVER_DEFAULTS', 'SOLVER_OPTIONS', 'SolverOptions',
           'TASK_DEFAULT', 'check', 'option', 'options_of']
