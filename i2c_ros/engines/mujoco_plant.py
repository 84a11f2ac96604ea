"""MuJoCo as the plant: one :meth:`MujocoPlant.step` advances a task's state by its ``dt``.

The plant answers the question the planner's model answers, ``x_{t+1}`` from ``x_t`` and
``u_t`` (method section 1), with a physics engine the planner did not write:

- **state**: the task's ``x = [q; v]`` over :attr:`Task.joint_names` in the task's order,
  written to and read from MuJoCo's ``qpos`` and ``qvel`` by joint name (hinge and slide
  joints: one coordinate each, so the two agree entry by entry).
- **input**: ``u`` over :attr:`Task.actuated_joints`, into the motor whose joint it is,
  clipped to the motor's control range (as the task's model clips to ``u_min, u_max``),
  held over the step.
- **time**: ``timestep`` (default the largest step of at most ``DEFAULT_TIMESTEP`` that
  divides ``dt``) times ``substeps = dt / timestep`` MuJoCo steps per task step, with the
  ``integrator`` (default ``implicitfast``: damping implicit, MuJoCo's recommended one).
- **process noise** (method section 8: the plant's ``w ~ N(0, S)`` per step): a
  generalised force, as on a real robot, not a jump of the state. A force ``F`` held over
  the step changes the velocity by ``M^-1 F dt`` (to first order in ``dt``; ``M`` the
  joint-space inertia at the step's start, armature included), so a velocity noise of
  covariance ``S_vv`` (the velocity block of :attr:`Task.process_noise`) is the force
  ``F = M dv / dt``, ``dv ~ N(0, S_vv)``, drawn once per step from the plant's seed. The
  position block of ``S`` is not applied: forces move ``q`` only through ``v`` (by about
  ``dt dv / 2`` in the step).
- **mismatch**: ``mass_scale`` multiplies every body's mass and inertia,
  ``damping_scale`` every joint's damping, in the MuJoCo model (the planner keeps the
  nominal robot), as the task arguments of the same names do for the built-in plant.

:func:`mujoco_plant` builds one for a URDF task (:mod:`.urdf_model`), a task built from
an MJCF file from that same file (:mod:`.mjcf_model`), the pendulum or the cart-pole
(:mod:`.toys`), or from an MJCF file given here whose joints and motors carry the task's
joint names. Every failure is one :class:`~.mujoco_import.PlantError` line.
"""
from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import numpy as np

from i2c_ros.engines.mjcf_model import mjcf_model, mjcf_path
from i2c_ros.engines.mujoco_import import PlantError, first_line, mujoco
from i2c_ros.engines.toys import TOYS, mjcf_spec, toy_spec
from i2c_ros.engines.urdf_model import urdf_model
from i2c_ros.tasks.task import Task

Array = np.ndarray
DEFAULT_TIMESTEP = 0.002
"""The longest MuJoCo step the plant takes by default (s; MuJoCo's own default)."""
INTEGRATORS = ('implicitfast', 'implicit', 'euler', 'rk4')
"""MuJoCo's integrators by the names the plant takes (``mjtIntegrator`` without ``mjINT_``)."""
_TOLERANCE = 1e-9


def substeps(dt: float, timestep: float | None) -> tuple[float, int]:
    """``(timestep, substeps)`` with ``substeps * timestep = dt`` (module docstring)."""
    if not (np.isfinite(dt) and dt > 0.0):
        raise PlantError(f'the task step dt must be positive, got {dt!r}')
    if timestep is None:
        count = int(np.ceil(dt / DEFAULT_TIMESTEP - _TOLERANCE))
        return dt / count, count
    if not (isinstance(timestep, (int, float)) and np.isfinite(timestep) and timestep > 0.0):
        raise PlantError(f'timestep must be a positive number of seconds, got {timestep!r}')
    count = max(1, int(round(dt / timestep)))
    if abs(count * timestep - dt) > _TOLERANCE * dt:
        raise PlantError(f'timestep {timestep:g} s does not divide the task step {dt:g} s')
    return float(timestep), count


def integrator(mj: Any, name: str) -> Any:
    """MuJoCo's ``mjtIntegrator`` of ``name`` (one of :data:`INTEGRATORS`)."""
    if name not in INTEGRATORS:
        raise PlantError(f'unknown integrator {name!r}; choose one of {", ".join(INTEGRATORS)}')
    return getattr(mj.mjtIntegrator, f'mjINT_{name.upper()}')


class MujocoPlant:
    """A compiled MuJoCo model stepping a task's state (module docstring).

    ``model`` and ``data`` are MuJoCo's; ``qpos``, ``qvel`` and ``motors`` index MuJoCo's
    arrays by the task's joints and inputs; ``note`` is a line on what the model left out
    (empty when nothing); ``digest`` the SHA-256 of the model as MJCF.
    """

    def __init__(self, task: Task, model: Any, timestep: float, count: int,
                 noise: bool = True, seed: int = 0, note: str = '', xml: str = '') -> None:
        mj = mujoco()
        self.mj, self.task, self.model = mj, task, model
        self.data = mj.MjData(model)
        self.dt, self.timestep, self.substeps = task.dt, timestep, count
        self.note = note
        self.digest = hashlib.sha256(xml.encode()).hexdigest() if xml else ''
        self.qpos, self.qvel = self._joint_index(task.joint_names)
        self.motors = self._motor_index(task.actuated_joints)
        self.lower = model.actuator_ctrlrange[self.motors, 0].copy()
        self.upper = model.actuator_ctrlrange[self.motors, 1].copy()
        self.noise = noise
        self.set_process_noise(task.process_noise)
        self.rng = np.random.default_rng(seed)
        self._dv, self._force = np.zeros(model.nv), np.zeros(model.nv)

    def set_process_noise(self, cov: Array) -> None:
        """The noise force from the velocity block of the state covariance ``cov`` from now on."""
        n = self.qvel.size
        block = np.asarray(cov, dtype=float)[n:, n:]
        self.noise_factor = np.linalg.cholesky(block + 1e-300 * np.eye(n)) \
            if self.noise and np.any(block) else None

    @property
    def version(self) -> str:
        """MuJoCo's version."""
        return str(self.mj.__version__)

    @property
    def integrator(self) -> str:
        """The integrator's name (one of :data:`INTEGRATORS`)."""
        return str(self.mj.mjtIntegrator(self.model.opt.integrator).name)[len('mjINT_'):].lower()

    def _joint_index(self, names: tuple[str, ...]) -> tuple[Array, Array]:
        mj, model = self.mj, self.model
        qpos, qvel = [], []
        for name in names:
            j = mj.mj_name2id(model, mj.mjtObj.mjOBJ_JOINT, name)
            if j < 0:
                raise PlantError(f'the MuJoCo model has no joint {name!r} of task '
                                 f'{self.task.name} (joints {list(names)})')
            if int(model.jnt_type[j]) not in (int(mj.mjtJoint.mjJNT_HINGE),
                                             int(mj.mjtJoint.mjJNT_SLIDE)):
                raise PlantError(f'joint {name!r} of the MuJoCo model is not a hinge or a slide')
            qpos.append(int(model.jnt_qposadr[j]))
            qvel.append(int(model.jnt_dofadr[j]))
        if model.nv != len(names):
            raise PlantError(f'the MuJoCo model has {model.nv} degrees of freedom, task '
                             f'{self.task.name} plans {len(names)}')
        return np.array(qpos, dtype=int), np.array(qvel, dtype=int)

    def _motor_index(self, joints: tuple[str, ...]) -> Array:
        mj, model = self.mj, self.model
        by_joint = {mj.mj_id2name(model, mj.mjtObj.mjOBJ_JOINT, int(model.actuator_trnid[a, 0])): a
                    for a in range(model.nu)
                    if int(model.actuator_trntype[a]) == int(mj.mjtTrn.mjTRN_JOINT)}
        missing = [j for j in joints if j not in by_joint]
        if missing or model.nu != len(joints):
            raise PlantError(f'the MuJoCo model needs one motor on each of {list(joints)} '
                             f'(missing {missing}, {model.nu} actuators)')
        return np.array([by_joint[j] for j in joints], dtype=int)

    def set_state(self, x: Array) -> None:
        """Write the task's state ``x = [q; v]`` into MuJoCo's ``qpos``, ``qvel``."""
        x = np.asarray(x, dtype=float)
        n = self.qpos.size
        if x.shape != (2 * n,) or not np.all(np.isfinite(x)):
            raise PlantError(f'a state of {self.task.name} is {2 * n} finite numbers, got '
                             f'shape {x.shape}')
        self.data.qpos[self.qpos] = x[:n]
        self.data.qvel[self.qvel] = x[n:]

    def state(self) -> Array:
        """The task's state ``[q; v]`` read from MuJoCo."""
        return np.concatenate([self.data.qpos[self.qpos], self.data.qvel[self.qvel]])

    def set_input(self, u: Array) -> None:
        """The motors' controls: ``u`` clipped to their control range."""
        u = np.asarray(u, dtype=float)
        if u.shape != (self.motors.size,) or not np.all(np.isfinite(u)):
            raise PlantError(f'an input of {self.task.name} is {self.motors.size} finite '
                             f'numbers, got shape {u.shape}')
        self.data.ctrl[self.motors] = np.clip(u, self.lower, self.upper)

    def _apply_noise(self, noisy: bool) -> None:
        """The step's noise force ``F = M dv / dt`` (module docstring), or none."""
        self._force[:] = 0.0
        if noisy and self.noise_factor is not None:
            self.mj.mj_fwdPosition(self.model, self.data)
            self._dv[:] = 0.0
            self._dv[self.qvel] = self.noise_factor @ self.rng.standard_normal(self.qvel.size)
            self.mj.mj_mulM(self.model, self.data, self._force, self._dv)
            self._force /= self.dt
        self.data.qfrc_applied[:] = self._force

    def step(self, x: Array, u: Array, noisy: bool = True) -> Array:
        """The state one task step ``dt`` after ``x`` under input ``u``.

        ``substeps`` MuJoCo steps, with the noise force when the plant has one and ``noisy``.
        """
        self.set_state(x)
        self.set_input(u)
        self._apply_noise(noisy)
        self.mj.mj_step(self.model, self.data, nstep=self.substeps)
        return self.state()

    def info(self) -> dict[str, object]:
        """The engine, its version, step, integrator and the model's hash (for records)."""
        return {'engine': 'mujoco', 'version': self.version, 'timestep': self.timestep,
                'substeps': self.substeps, 'integrator': self.integrator,
                'model_sha256': self.digest}


def _spec(task: Task, mjcf: str | Path | None) -> tuple[Any, str]:
    """The MuJoCo spec of ``task`` and its note (module docstring)."""
    if mjcf:
        return mjcf_spec(mjcf), ''
    if mjcf_path(task):
        return mjcf_model(task), ''
    if getattr(task.arm, 'robot', None) is not None:
        built = urdf_model(task)
        return built.spec, built.note
    if task.name in TOYS:
        return toy_spec(task.name), ''
    raise PlantError(f'task {task.name!r} has no MuJoCo model: give an MJCF file (mjcf=...) '
                     f'or use a URDF task, {" or ".join(TOYS)}')


def _scale(model: Any, mass_scale: float, damping_scale: float) -> None:
    """Mass and damping mismatch on the compiled model (module docstring)."""
    for name, value in (('mass_scale', mass_scale), ('damping_scale', damping_scale)):
        if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0.0):
            raise PlantError(f'{name} must be a positive number, got {value!r}')
    model.body_mass[:] *= mass_scale
    model.body_inertia[:] *= mass_scale
    model.dof_damping[:] *= damping_scale


def mujoco_plant(task: Task, *, timestep: float | None = None,
                 integrator_name: str = 'implicitfast', mass_scale: float = 1.0,
                 damping_scale: float = 1.0, noise: bool = True, seed: int = 0,
                 mjcf: str | Path | None = None) -> MujocoPlant:
    """The MuJoCo plant of ``task`` (module docstring); its note, if any, goes to ``note``."""
    mj = mujoco()
    spec, note = _spec(task, mjcf)
    step, count = substeps(float(task.dt), timestep)
    spec.option.timestep = step
    spec.option.integrator = integrator(mj, integrator_name)
    try:
        model = spec.compile()
    except Exception as error:  # noqa: BLE001 - MuJoCo's compiler raises several types
        raise PlantError(f'MuJoCo cannot compile the model of {task.name}: '
                         f'{first_line(error)}') from None
    _scale(model, mass_scale, damping_scale)
    return MujocoPlant(task, model, step, count, noise, seed, note, spec.to_xml())


__all__ = ['DEFAULT_TIMESTEP', 'INTEGRATORS', 'MujocoPlant', 'integrator', 'mujoco_plant',
           'substeps']
