"""URDF tasks: locked joints (a reduced model), armature, implicit dissipation, frame names."""
from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip('pinocchio')
pytest.importorskip('example_robot_data')

from i2c_ros.tasks.robots import load_robot, urdf_task  # noqa: E402
from i2c_ros.tasks.robots.description import urdf_armature  # noqa: E402
from i2c_ros.tasks.validation import TaskError  # noqa: E402

DT = 0.01
PANDA_ARM = tuple(f'panda_joint{i}' for i in range(1, 8))
PANDA_Q0 = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)


def _jacobian(task, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    c = task.compiled
    y, J = np.empty(task.nx), np.empty((task.nx, task.nx + task.nu))
    c.dynamics_jacobian(c.params, np.concatenate([x, u]), y, J)
    return J


def _central(task, x: np.ndarray, u: np.ndarray, h: float = 1e-6) -> np.ndarray:
    z = np.concatenate([x, u])
    cols = []
    for e in np.eye(z.size):
        a, b = z + h * e, z - h * e
        cols.append((task.dynamics(a[None, :task.nx], a[None, task.nx:])[0]
                     - task.dynamics(b[None, :task.nx], b[None, task.nx:])[0]) / (2 * h))
    return np.stack(cols, axis=1)


def _reference(model, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float
               ) -> tuple[np.ndarray, np.ndarray]:
    """Semi-implicit Euler on ``pinocchio.aba`` of ``model`` (armature, damping as set)."""
    data = model.createData()
    a = pin.aba(model, data, q, v, tau - np.asarray(model.damping) * v)
    v_next = v + dt * a
    return q + dt * v_next, v_next


def test_a_frame_name_shared_by_a_link_and_its_joint_is_the_link() -> None:
    robot = load_robot('z1')  # link gripperStator and its fixed joint share the name
    joint, R, t = robot.frame('gripperStator')
    model = robot.model
    body = [f for f in model.frames if f.name == 'gripperStator' and str(f.type) == 'BODY'][0]
    assert joint == int(body.parentJoint) - 1
    np.testing.assert_array_equal(t, body.placement.translation)


def test_planned_joints_lock_the_rest_where_q0_puts_them() -> None:
    q_full = PANDA_Q0 + (0.03, 0.01)
    task = urdf_task('panda', frame='panda_hand_tcp', planned_joints=PANDA_ARM, q0=q_full,
                     dt=DT, compiled=False)
    assert task.joint_names == PANDA_ARM and task.nx == 14 and task.nu == 7
    assert task.locked_joints == ('panda_finger_joint1', 'panda_finger_joint2')
    assert task.locked_positions == (0.03, 0.01)
    np.testing.assert_array_equal(task.x0[:7], PANDA_Q0)
    # the tool frame of the reduced model is the full model's with the fingers there
    full = load_robot('panda')
    data = full.model.createData()
    pin.framesForwardKinematics(full.model, data, np.array(q_full))
    np.testing.assert_allclose(task.phi(task.x0[None])[0, 14:],
                               data.oMf[full.model.getFrameId('panda_hand_tcp')].translation,
                               rtol=0, atol=1e-12)
    same = urdf_task('panda', frame='panda_hand_tcp', q0=PANDA_Q0, dt=DT, compiled=False,
                     locked_joints={'panda_finger_joint1': 0.03, 'panda_finger_joint2': 0.01})
    assert same.joint_names == task.joint_names
    assert same.locked_positions == task.locked_positions


@pytest.mark.parametrize('compiled', [True, False])
def test_locked_step_is_pinocchios_reduced_model(compiled: bool) -> None:
    """The locked link rides on its parent: the step is ``aba`` of the reduced model."""
    task = urdf_task('double_pendulum', frame='link2', u_max=5.0, dt=DT, compiled=compiled,
                     locked_joints={'joint2': 0.4}, implicit_damping=False)
    assert task.joint_names == ('joint1',) and task.locked_joints == ('joint2',)
    full = load_robot('double_pendulum').model
    reduced = pin.buildReducedModel(full, [2], np.array([0.0, 0.4]))
    rng = np.random.default_rng(0)
    for _ in range(5):
        x, u = rng.uniform(-2.0, 2.0, 2), rng.uniform(-5.0, 5.0, 1)
        q, v = _reference(reduced, x[:1], x[1:], u, DT)
        np.testing.assert_allclose(task.dynamics(x[None], u[None])[0],
                                   np.concatenate([q, v]), rtol=0, atol=1e-10)
    # locking changes the dynamics: the free double pendulum's first joint moves otherwise
    free = urdf_task('double_pendulum', frame='link2', u_max=5.0, dt=DT, compiled=False,
                     implicit_damping=False)
    x2 = np.array([0.3, 0.4, 0.0, 0.0])
    assert abs(free.dynamics(x2[None], np.zeros((1, 2)))[0, 2]
               - task.dynamics(np.array([[0.3, 0.0]]), np.zeros((1, 1)))[0, 1]) > 1e-6


@pytest.mark.parametrize('kwargs,expected', [
    ({'planned_joints': ['panda_joint1', 'nope']}, 'must name joints'),
    ({'locked_joints': ['nope']}, 'not joints of'),
    ({'planned_joints': ['panda_joint1'], 'locked_joints': ['panda_joint1']},
     'both planned and locked'),
    ({'locked_joints': {'panda_finger_joint1': 0.5}}, 'not in its limits'),
    ({'locked_joints': list(PANDA_ARM) + ['panda_finger_joint1', 'panda_finger_joint2']},
     'leaves no joint'),
    ({'planned_joints': 'panda_joint1'}, 'list of joint names'),
    ({'armature': -1.0}, 'armature must be'),
    ({'armature': {'panda_finger_joint1': 0.1}, 'planned_joints': PANDA_ARM},
     'not planned joints'),
])
def test_joint_argument_errors_are_one_line(kwargs: dict, expected: str) -> None:
    with pytest.raises(TaskError) as error:
        urdf_task('panda', compiled=False, **kwargs)
    assert expected in str(error.value) and '\n' not in str(error.value)


def _with_armature(model, armature: np.ndarray):
    model = model.copy()
    model.armature = np.asarray(armature, dtype=float)
    return model


@pytest.mark.parametrize('compiled', [True, False])
def test_armature_is_pinocchios_with_its_exact_jacobian(compiled: bool) -> None:
    """Step and Jacobian equal ``aba`` and ``computeABADerivatives`` with the armature."""
    armature = np.array([0.02, 0.005])
    task = urdf_task('double_pendulum', frame='link2', u_max=5.0, dt=DT, compiled=compiled,
                     armature=armature, implicit_damping=False)
    model = _with_armature(load_robot('double_pendulum').model, armature)
    data = model.createData()
    rng = np.random.default_rng(1)
    x, u = np.concatenate([rng.uniform(-2, 2, 2), rng.normal(0, 1, 2)]), rng.uniform(-4, 4, 2)
    q, v = _reference(model, x[:2], x[2:], u, DT)
    np.testing.assert_allclose(task.dynamics(x[None], u[None])[0], np.concatenate([q, v]),
                               rtol=0, atol=1e-12)
    tau = u - np.asarray(model.damping) * x[2:]
    pin.computeABADerivatives(model, data, x[:2], x[2:], tau)
    Minv = np.triu(data.Minv) + np.triu(data.Minv, 1).T
    dv = DT * np.hstack([data.ddq_dq, data.ddq_dv - Minv @ np.diag(model.damping), Minv])
    dv[:, 2:4] += np.eye(2)
    dq = DT * dv
    dq[:, :2] += np.eye(2)
    expected = np.vstack([dq, dv])
    if compiled:
        np.testing.assert_allclose(_jacobian(task, x, u), expected, rtol=0, atol=1e-10)
    np.testing.assert_allclose(_central(task, x, u), expected, rtol=0, atol=1e-6)
    bare = urdf_task('double_pendulum', frame='link2', u_max=5.0, dt=DT, compiled=compiled,
                     implicit_damping=False)
    assert np.abs(bare.dynamics(x[None], u[None]) - task.dynamics(x[None], u[None])).max() > 1e-4


def test_armature_by_name_overrides_the_urdf() -> None:
    task = urdf_task('double_pendulum', frame='link2', u_max=5.0, dt=DT, compiled=False,
                     armature={'joint2': 0.01}, implicit_damping=False)
    L = task.dynamics.__self__.layout  # the Pinocchio path's parameter layout
    np.testing.assert_array_equal(task.dynamics.__self__.p[L.armature], [0.0, 0.01])


def test_urdf_armature_from_dynamics_and_drake_transmissions() -> None:
    text = ('<robot name="r" xmlns:drake="http://drake.mit.edu"><link name="a"/>'
            '<joint name="j1" type="revolute"><dynamics damping="0.1" armature="0.25"/></joint>'
            '<joint name="j2" type="revolute"/><joint name="j3" type="revolute"/>'
            '<transmission name="t"><joint name="j2"/><actuator name="m">'
            '<drake:rotor_inertia value="2e-5"/><drake:gear_ratio value="100"/></actuator>'
            '</transmission></robot>')
    found = urdf_armature(text)
    assert found['j1'] == 0.25 and 'j3' not in found
    assert found['j2'] == pytest.approx(0.2)
    assert urdf_armature(text.replace(' xmlns:drake="http://drake.mit.edu"', '')) == found
    assert urdf_armature('<robot') == {}


@pytest.mark.parametrize('compiled', [True, False])
def test_implicit_dissipation_is_backward_euler_for_the_damping(compiled: bool) -> None:
    """``(M + dt b)(v' - v) = dt (u - b v - h)``: aba with ``dt b`` as armature."""
    task = urdf_task('double_pendulum', frame='link2', u_max=5.0, dt=0.03, compiled=compiled,
                     damping=[3.0, 2.0])
    model = load_robot('double_pendulum').model.copy()
    model.damping = np.array([3.0, 2.0])
    model.armature = 0.03 * model.damping
    rng = np.random.default_rng(2)
    x, u = np.concatenate([rng.uniform(-2, 2, 2), rng.normal(0, 1, 2)]), rng.uniform(-4, 4, 2)
    q, v = _reference(model, x[:2], x[2:], u, 0.03)
    np.testing.assert_allclose(task.dynamics(x[None], u[None])[0], np.concatenate([q, v]),
                               rtol=0, atol=1e-12)


@pytest.mark.parametrize('compiled', [True, False])
def test_implicit_friction_jacobian_is_exact(compiled: bool) -> None:
    """With smoothed friction the chain rule through ``d(v)`` is in the Jacobian."""
    task = urdf_task('double_pendulum', frame='link2', u_max=5.0, dt=0.02, compiled=compiled,
                     friction=[0.5, 0.3], friction_eps=0.1, armature=[0.01, 0.002])
    x = np.array([0.4, -0.3, 0.05, -0.08])  # velocities where tanh(v / eps) bends
    u = np.array([0.7, -0.2])
    expected = _central(task, x, u, h=1e-7)
    plain = urdf_task('double_pendulum', frame='link2', u_max=5.0, dt=0.02, compiled=False,
                      friction=[0.5, 0.3], friction_eps=0.1, armature=[0.01, 0.002])
    J = _jacobian(task, x, u) if compiled else plain.dynamics.__self__.step_jacobian(x, u)
    np.testing.assert_allclose(J, expected, rtol=0, atol=1e-6)
    np.testing.assert_allclose(J, plain.dynamics.__self__.step_jacobian(x, u), rtol=0,
                               atol=1e-10)


def test_implicit_dissipation_keeps_a_light_damped_wrist_stable() -> None:
    """z1: URDF damping 1 N m s and friction 1 N m on joints of 1e-3 kg m^2 and less."""
    kwargs = dict(planned_joints=[f'joint{i}' for i in range(1, 7)], dt=0.02, compiled=False,
                  q0=[0.0, 0.26, -0.26, 0.0, 0.0, 0.0, 0.0])
    radius = {}
    for implicit in (False, True):
        task = urdf_task('z1', implicit_damping=implicit, **kwargs)  # type: ignore[arg-type]
        A = task.dynamics.__self__.step_jacobian(task.x0, task.input_prior_mean[0])[:, :12]
        radius[implicit] = np.abs(np.linalg.eigvals(A)).max()
    assert radius[False] > 100.0 and radius[True] < 1.05
