"""The solver's and the receding-horizon planner's options: one typed source (ROS-free).

Two frozen dataclasses. :class:`SolverOptions` holds the settings of the i2c method that
:class:`~i2c_ros.solver.i2c.I2C` takes as keywords (method sections 2-6);
:class:`PlannerOptions` holds the receding-horizon planner's own settings (warm starts and
replans, section 5) and a ``solver`` section, the :class:`SolverOptions` it passes whole to
``I2C``. Two objects, because the solver runs without the planner (``i2c-ros solve``, the
evaluation); one section inside the other, because the planner owns exactly one solver.
Names are unique across both, so the flat front ends (ROS parameters, the YAML files, the
CLI flags) address each option by one name: :data:`OPTIONS`.

Each field's default is the one place that default lives; its metadata (an :class:`Option`)
gives the range or choices, the description, whether a change restarts the plan cold,
whether it is read-only and when a change applies. The ROS parameter descriptors
(:mod:`i2c_ros.ros.parameters`), the ``i2c-ros solve`` flags and
:class:`~i2c_ros.planner.receding_horizon.RecedingHorizon` are generated from or validated by it.
Constructing an options object validates it: :class:`OptionsError` carries one readable
reason per bad value (an int given for a float is accepted and converted, a bool is never
an int). Front ends carry scalars only, so ``0`` stands for "the task's default" (``alpha``,
``input_prior_cov``, ``horizon``, ``model_process_noise``) or "none" (``alpha_max``);
:meth:`SolverOptions.to_i2c_kwargs` translates to ``I2C``'s keywords.

``alpha_max`` has one default, 1.0, offline and in the node. In a receding horizon the
M-step grows alpha geometrically near a solved task, so the node needs the ceiling (README,
"Alpha in a receding horizon"). Offline it changes nothing measured: over the Table 1 i2c
columns (pendulum 200, cartpole 100 iterations; CE and S; expert, open loop, feedback;
input-prior draws 0-9 in (CE, E), and c = 0) alpha never exceeded 0.045.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, TypedDict, TypeVar, cast

from i2c_ros.inference.rules import RULES
from i2c_ros.solver.constants import (
    EXECUTION_GATES,
    GATES,
    MODES,
    OPT_SCHEDULES,
    SCHEDULES,
)

Scalar = bool | int | float | str
T = TypeVar('T', bool, int, float, str)
_META = 'i2c_ros.option'

_KINDS = {bool: 'true or false', int: 'an integer', float: 'a number', str: 'a string'}
SOLVER_ARGUMENTS = ('input_prior_mean', 'unscented', 'linearize_eps', 'compiled')
"""``I2C`` keywords that are not options: problem data (the ``(H, nu)`` input prior mean),
the rules' numerical constants and the implementation switch (compiled or numpy path)."""


@dataclass(frozen=True)
class Option:
    """One option: name, default (which fixes its type), range or choices and meaning.

    ``cold``: a change restarts the receding-horizon plan cold. ``applies``: when a change
    takes effect in the planner node.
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

    @property
    def kind(self) -> type:
        """``bool``, ``int``, ``float`` or ``str``: the type of the default."""
        return type(self.default)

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
           read_only: bool = False, applies: str = 'at the next replan') -> T:
    """A dataclass field with its default and :class:`Option` metadata."""
    meta = {'description': description, 'low': low, 'high': high,
            'choices': tuple(choices), 'cold': cold, 'read_only': read_only,
            'applies': applies}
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


class I2CKwargs(TypedDict):
    """``I2C``'s keyword options, as :meth:`SolverOptions.to_i2c_kwargs` gives them."""

    inference: str
    mode: str
    gate: str
    p: float
    certainty_equivalent: bool
    alpha: float | None
    alpha_adaptive: bool
    alpha_damping: float
    alpha_max: float
    input_prior_cov: float | None
    smooth_terminal: bool
    covariance_control: bool | str
    schedule: str
    open_loop_iterations: int
    tempered_prior_scale: float
    execution_gate: str
    gate_per_trajectory: bool


@dataclass(frozen=True)
class SolverOptions:
    """The i2c solver's options (method sections 2-6); see :class:`I2CKwargs`."""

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
                          'default (method section 7).', low=0.0, high=1e6, cold=True)
    alpha_adaptive: bool = option(True, 'Learn alpha by the M-step (method section 5).')
    alpha_damping: float = option(0.95, 'M-step damping c: the ratio of 1/alpha per '
                                  'iteration is clipped to [c, 2 - c]; 1 freezes alpha '
                                  '(method section 5).', low=0.0, high=1.0)
    alpha_max: float = option(1.0, 'Ceiling of the learned alpha; 0 means none. Near a '
                              'solved task the M-step alone grows alpha without bound.',
                              low=0.0, high=1e6)
    input_prior_cov: float = option(0.0, 'Input prior variance for the cold start and the '
                                    'padded tail; 0 means the task default.', low=0.0,
                                    high=1e8, cold=True)
    smooth_terminal: bool = option(True, "Smooth from the terminal cost; false is the "
                                   "ablation of the research code's smoother, which never "
                                   "sees it (method section 2, step 4).")
    covariance_control: str = option('off', 'Covariance control towards the task\'s target '
                                     'terminal distribution (method section 6): anneal '
                                     '(beta = 1 / iteration) or exact (beta = 0).',
                                     choices=('off', *SCHEDULES))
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

    def __post_init__(self) -> None:
        _validate(self, SolverOptions)

    def to_i2c_kwargs(self) -> I2CKwargs:
        """``I2C``'s keywords: 0 becomes ``None`` (task default) or ``inf`` (no ceiling)."""
        return I2CKwargs(
            inference=self.inference, mode=self.mode, gate=self.gate, p=self.gate_probability,
            certainty_equivalent=self.certainty_equivalent, alpha=self.alpha or None,
            alpha_adaptive=self.alpha_adaptive, alpha_damping=self.alpha_damping,
            alpha_max=self.alpha_max or math.inf, input_prior_cov=self.input_prior_cov or None,
            smooth_terminal=self.smooth_terminal,
            covariance_control=self.covariance_control != 'off' and self.covariance_control,
            schedule=self.schedule, open_loop_iterations=self.open_loop_iterations,
            tempered_prior_scale=self.tempered_prior_scale,
            execution_gate=self.execution_gate, gate_per_trajectory=self.gate_per_trajectory)

    @classmethod
    def from_mapping(cls, values: Mapping[str, object]) -> SolverOptions:
        """Options from flat ``values`` (defaults for the rest); unknown names are refused."""
        reasons = check(values, {o.name: o for o in SOLVER_OPTIONS})
        if reasons:
            raise OptionsError(reasons)
        return cls(**cast(dict[str, Any], dict(values)))

    def values(self) -> dict[str, Scalar]:
        """Every option by name."""
        return {o.name: getattr(self, o.name) for o in options_of(SolverOptions)}


@dataclass(frozen=True)
class PlannerOptions:
    """The receding-horizon planner's options and its solver's (method section 5)."""

    horizon: int = option(0, 'Planning horizon in steps of the task dt; 0 means the task '
                          'default.', low=0, high=5000, cold=True)
    iterations_per_replan: int = option(10, 'EM iterations of each warm-started replan.',
                                        low=1, high=1000)
    warmup_iterations: int = option(200, 'EM iterations of the cold solve made before the '
                                    'first command and after a solver failure or a state '
                                    'timeout.', low=1, high=10000)
    model_process_noise: float = option(0.0, 'Process noise variance of the planning model '
                                        'in the S setting (times identity); 0 means the '
                                        'task default.', low=0.0, high=10.0, cold=True)
    refresh_input_cov: bool = option(True, 'Warm starts keep the previous means and gains '
                                     'but reset the conditional input covariance to the '
                                     'input prior, so that replans do not stiffen the plan '
                                     'over a run.')
    expert_execution: bool = option(True, 'Commands from the expert controller; false: the '
                                    'time-varying linear-Gaussian controller.')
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

    def cold_changes(self, other: PlannerOptions) -> tuple[str, ...]:
        """Names of the cold options (:attr:`Option.cold`) whose values differ in ``other``."""
        mine, theirs = self.values(), other.values()
        return tuple(name for name in COLD_OPTIONS if mine[name] != theirs[name])


def zero_means(name: str) -> str | None:
    """What ``0`` stands for in option ``name`` ('the task default', 'none'), or None."""
    opt = OPTIONS.get(name)
    if opt is not None and '0 means the task default' in opt.description:
        return 'the task default'
    if opt is not None and '0 means none' in opt.description:
        return 'none'
    return None


SOLVER_OPTIONS = options_of(SolverOptions)
PLANNER_OPTIONS = options_of(PlannerOptions) + SOLVER_OPTIONS
OPTIONS: dict[str, Option] = {o.name: o for o in PLANNER_OPTIONS}
"""Every solver and planner option by its (flat, unique) name."""
COLD_OPTIONS = tuple(o.name for o in PLANNER_OPTIONS if o.cold)
_SOLVER_NAMES = frozenset(o.name for o in SOLVER_OPTIONS)
SOLVER_DEFAULTS = SolverOptions()
"""The solver's defaults; ``SOLVER_DEFAULTS.to_i2c_kwargs()`` gives ``I2C``'s."""

__all__ = ['COLD_OPTIONS', 'I2CKwargs', 'OPTIONS', 'Option', 'OptionsError', 'PLANNER_OPTIONS',
           'PlannerOptions', 'SOLVER_ARGUMENTS', 'SOLVER_DEFAULTS', 'SOLVER_OPTIONS',
           'SolverOptions', 'check', 'option', 'options_of', 'zero_means']
