"""URDF tasks through Pinocchio: the model against Pinocchio, errors, registry, a solve."""
from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip('pinocchio')
pytest.importorskip('example_robot_data')

from i2c_ros import tasks  # noqa: E402
from i2c_ros.inference.rules import LINEARIZE, make_points  # noqa: E402
from i2c_ros.solver.i2c import I2C  # noqa: E402
from i2c_ros.tasks.robots import double_pendulum, load_robot, ur5_reach, urdf_task  # noqa: E402
from i2c_ros.tasks.robots.description import _example_robot  # noqa: E402
from i2c_ros.tasks.validation import TaskError  # noqa: E402

DT = 0.01


def reference_step(robot_name: str, x: np.ndarray, u: np.ndarray, dt: float,
                   mass_scale: float = 1.0, implicit: bool = True,
                   armature: np.ndarray | float = 0.0) -> np.ndarray:
    """Semi-implicit Euler on ``pinocchio.aba`` with the URDF's damping (written here).

    ``implicit``: the damping backward Euler, ``(M + armature + dt b) (v' - v) = dt (u - b v
    - h)``, Pinocchio's armature standing in for ``dt b``.
    """
    robot = load_robot(robot_name)
    model = robot.model.copy()
    for j in range(1, model.njoints):
        model.inertias[j] = pin.Inertia.FromDynamicParameters(
            mass_scale * model.inertias[j].toDynamicParameters())
    model.armature = np.zeros(robot.nj) + armature + (dt * robot.damping if implicit else 0.0)
    data = model.createData()
    n = robot.nj
    q, v = x[:n], x[n:]
    a = pin.aba(model, data, robot.pinocchio_q(q), v, u - robot.damping * v)
    v_next = v + dt * a
    return np.concatenate([q + dt * v_next, v_next])


def random_batch(n: int, nu: int, B: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = np.hstack([rng.uniform(-3.0, 3.0, (B, n)), rng.normal(0.0, 1.0, (B, n))])
    return x, rng.uniform(-10.0, 10.0, (B, nu))


ROBOTS = [('ur5', 'tool0'), ('double_pendulum', 'link2')]


def _task(name: str, frame: str, compiled: bool, **kw: object) -> tasks.Task:
    return urdf_task(name, frame=frame, u_max=1e3, v_max=np.inf, dt=DT, compiled=compiled,
                     **kw)  # type: ignore[arg-type]


@pytest.mark.parametrize('compiled', [True, False])
def test_velocity_bound_is_the_identity_below_and_increasing_above(compiled: bool) -> None:
    bounded = urdf_task('ur5', frame='tool0', dt=DT, compiled=compiled)  # URDF: 3.15 rad/s
    free = _task('ur5', 'tool0', compiled)
    x, u = random_batch(6, 6, 64, seed=7)
    x[:, 6:] *= 0.1
    slow = np.all(np.abs(free.dynamics(x, 0.0 * u)[:, 6:]) < 3.0, axis=1)
    np.testing.assert_allclose(bounded.dynamics(x[slow], 0.0 * u[slow]),
                               free.dynamics(x[slow], 0.0 * u[slow]), atol=1e-12)
    x[:] = x[0]
    x[:, 6:] = np.linspace(-20.0, 20.0, 64)[:, None]
    v = bounded.dynamics(x, 0.0 * u)[:, 6:]
    assert np.all(np.abs(v) < 2 * 3.2) and np.all(np.diff(v[:, 0]) > 0)


@pytest.mark.parametrize('implicit', [True, False])
@pytest.mark.parametrize('compiled', [True, False])
@pytest.mark.parametrize('name,frame', ROBOTS)
def test_step_equals_pinocchio_aba(name: str, frame: str, compiled: bool, implicit: bool
                                   ) -> None:
    task = _task(name, frame, compiled, implicit_damping=implicit)
    x, u = random_batch(task.nx // 2, task.nu, 16, seed=1)
    ours = task.dynamics(x, u)
    ref = np.array([reference_step(name, x[b], u[b], DT, implicit=implicit)
                    for b in range(16)])
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-9)
    if load_robot(name).damping.any():  # the two steps differ where the URDF damps
        other = _task(name, frame, compiled, implicit_damping=not implicit).dynamics(x, u)
        assert np.abs(other - ours).max() > 1e-6


def test_mass_scale_is_the_scaled_robot() -> None:
    task = _task('ur5', 'tool0', True, mass_scale=1.3)
    x, u = random_batch(6, 6, 8, seed=2)
    ref = np.array([reference_step('ur5', x[b], u[b], DT, 1.3) for b in range(8)])
    np.testing.assert_allclose(task.dynamics(x, u), ref, rtol=0, atol=1e-9)
    nominal = _task('ur5', 'tool0', True).dynamics(x, u)
    assert np.abs(nominal - ref).max() > 1e-4


def test_inputs_are_clipped_to_the_urdf_effort_limits() -> None:
    task = urdf_task('ur5', frame='tool0', dt=DT)
    np.testing.assert_array_equal(task.u_max, [150, 150, 150, 28, 28, 28])
    x, _ = random_batch(6, 6, 1, seed=3)
    big = np.full((1, 6), 1e4)
    np.testing.assert_allclose(task.dynamics(x, big), task.dynamics(x, task.u_max[None]),
                               atol=1e-12)


@pytest.mark.parametrize('compiled', [True, False])
@pytest.mark.parametrize('name,frame', ROBOTS)
def test_features_equal_pinocchio_kinematics(name: str, frame: str, compiled: bool) -> None:
    task = _task(name, frame, compiled)
    robot = load_robot(name)
    data = robot.model.createData()
    x, _ = random_batch(robot.nj, robot.nj, 10, seed=4)
    phi = task.phi(x)
    for b in range(10):
        pin.framesForwardKinematics(robot.model, data, robot.pinocchio_q(x[b, :robot.nj]))
        np.testing.assert_allclose(phi[b, 2 * robot.nj:],
                                   data.oMf[robot.model.getFrameId(frame)].translation,
                                   rtol=0, atol=1e-12)
        np.testing.assert_array_equal(phi[b, :2 * robot.nj], x[b])


@pytest.mark.parametrize('compiled', [True, False])
def test_linearisation_stencil_gives_pinocchio_derivatives(compiled: bool) -> None:
    """The solver's central difference of the stencil is computeABADerivatives' Jacobian."""
    task = _task('ur5', 'tool0', compiled)
    n, nx, nu = 6, 12, 6
    x, u = random_batch(n, nu, 1, seed=5)
    m = np.concatenate([x[0], 0.1 * u[0]])
    pts = np.empty((2 * (nx + nu) + 1, nx + nu))
    make_points(LINEARIZE, m, np.eye(nx + nu), np.array([1.0, 2.0, 0.0, 1e-6]), pts,
                np.empty(len(pts)), np.empty(len(pts)))
    Y = task.dynamics(pts[:, :nx], pts[:, nx:])
    N = nx + nu
    J = (Y[:N] - Y[N:2 * N]).T / (pts[np.arange(N), np.arange(N)] - pts[N + np.arange(N),
                                                                          np.arange(N)])
    robot = load_robot('ur5')
    data = robot.model.createData()
    q, v, uu = m[:n], m[n:nx], m[nx:]
    pin.computeABADerivatives(robot.model, data, q, v, uu)
    Minv = np.triu(data.Minv) + np.triu(data.Minv, 1).T
    dv = DT * np.hstack([data.ddq_dq, data.ddq_dv, Minv])
    dv[:, n:nx] += np.eye(n)
    dq = DT * dv
    dq[:, :n] += np.eye(n)
    np.testing.assert_allclose(J, np.vstack([dq, dv]), rtol=0, atol=1e-8)
    np.testing.assert_allclose(Y[-1], task.dynamics(m[None, :nx], m[None, nx:])[0], atol=1e-12)
    if compiled:
        c = task.compiled
        assert c.jacobians
        y, Jc = np.empty(nx), np.empty((nx, N))
        c.dynamics_jacobian(c.params, m, y, Jc)
        np.testing.assert_allclose(Jc, np.vstack([dq, dv]), rtol=0, atol=1e-9)
        np.testing.assert_array_equal(y, Y[-1])
        nphi = task.phi(m[None, :nx]).shape[1]
        y, Jf = np.empty(nphi), np.empty((nphi, nx))
        c.features_jacobian(c.params, m[:nx], y, Jf)
        np.testing.assert_array_equal(y, task.phi(m[None, :nx])[0])
        np.testing.assert_array_equal(Jf[:nx], np.eye(nx))
        h = 1e-6
        fd = np.stack([(task.phi((m[:nx] + h * e)[None])[0] - task.phi((m[:nx] - h * e)[None])[0])
                       / (2 * h) for e in np.eye(nx)], axis=1)
        np.testing.assert_allclose(Jf, fd, rtol=0, atol=1e-8)


def _one_line(error: pytest.ExceptionInfo[TaskError]) -> str:
    text = str(error.value)
    assert '\n' not in text
    return text


def test_bad_urdf_is_one_line() -> None:
    with pytest.raises(TaskError) as error:
        urdf_task(urdf='<robot name="r"><link name="a"/><joint name="j" type="revolute">'
                       '<parent link="a"/><child link="missing"/></joint></robot>')
    assert 'not a valid URDF' in _one_line(error)


@pytest.mark.parametrize('kwargs,expected', [
    ({'robot': 'no_such_robot'}, 'unknown robot'),
    ({'robot': '/nonexistent/robot.urdf'}, 'no URDF file'),
    ({'robot': 'double_pendulum'}, 'no effort limit'),
    ({'robot': 'ur5', 'frame': 'no_frame'}, "no frame 'no_frame'"),
    ({'robot': 'ur5', 'actuated': ['elbow', 'x']}, 'must name joints'),
    ({'robot': 'ur5', 'target_position': [0.1, 0.2, 0.3]}, 'needs the end-effector frame'),
    ({'robot': 'ur5', 'u_max': [1.0, 2.0]}, 'u_max must be'),
])
def test_task_errors_are_one_line(kwargs: dict[str, object], expected: str) -> None:
    with pytest.raises(TaskError) as error:
        urdf_task(**kwargs)  # type: ignore[arg-type]
    assert expected in _one_line(error)


def test_floating_joint_is_refused() -> None:
    text = ('<robot name="r"><link name="a"/><link name="b"><inertial><mass value="1"/>'
            '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
            '<joint name="j" type="floating"><parent link="a"/><child link="b"/></joint>'
            '</robot>')
    with pytest.raises(TaskError) as error:
        urdf_task(urdf=text, u_max=1.0)
    assert 'URDF tasks take revolute' in _one_line(error)


def test_registry_builds_robot_tasks_by_name_and_from_robot_description() -> None:
    task = tasks.make('double_pendulum')
    assert task.joint_names == ('joint1', 'joint2') and task.nx == 4 and task.nu == 2
    assert np.all(task.u_max < [0.75, 0.33])  # below the static gravity torques
    text = _example_robot('ur5')
    from_text = tasks.make('urdf', {'urdf': text, 'frame': 'tool0',
                                    'target_position': [0.45, 0.25, 0.45]})
    assert from_text.joint_names == ur5_reach().joint_names
    assert from_text.joint_names[0] == 'shoulder_pan_joint'
    with pytest.raises(TaskError) as error:
        tasks.make('urdf', {'urdf': '<robot name="broken">'})
    assert 'not a valid URDF' in _one_line(error)


def test_gravity_torque_target_holds_the_goal_pose() -> None:
    """The torque target is the static gravity torque at the goal: the pose stays put."""
    task = ur5_reach()
    n = 6
    x = np.concatenate([task.zT_target[:n], np.zeros(n)])
    u = task.z_target[-task.nu:]
    np.testing.assert_allclose(task.dynamics(x[None], u[None])[0], x, atol=1e-12)


def test_ur5_reach_solves_to_the_target() -> None:
    task = ur5_reach()
    sol = I2C(task, inference='linearize', mode='feedback').solve(iterations=40)
    tool = task.phi(sol.state_mean[-1:])[0, 12:]
    assert np.linalg.norm(tool - task.zT_target[12:]) < 0.01


def test_double_pendulum_is_compiled_and_numpy_paths_agree() -> None:
    compiled, plain = double_pendulum(), double_pendulum(compiled=False)
    x, u = random_batch(2, 2, 12, seed=6)
    np.testing.assert_allclose(compiled.dynamics(x, u), plain.dynamics(x, u), atol=1e-9)
    a = I2C(compiled, inference='cubature', mode='feedback').solve(iterations=3)
    b = I2C(plain, inference='cubature', mode='feedback').solve(iterations=3)
    np.testing.assert_allclose(a.policy.K, b.policy.K, rtol=1e-6, atol=1e-6)


def test_host_flags_are_given_only_to_a_cpu_with_both_features(monkeypatch) -> None:
    import llvmlite.binding as llvm

    from i2c_ros.tasks.robots import native

    monkeypatch.setattr(llvm, 'get_host_cpu_features', lambda: {'avx2': True, 'fma': True})
    assert native.host_flags() == ('-mavx2', '-mfma')
    monkeypatch.setattr(llvm, 'get_host_cpu_features', lambda: {'avx2': True, 'fma': False})
    assert native.host_flags() == ()
    monkeypatch.setattr(llvm, 'get_host_cpu_features', lambda: {})
    assert native.host_flags() == ()


DOWN = (1.0, 0.0, 0.0, 0.0)  # tool0 pointing down (pi about the base's x axis)


def _fd_jacobian(task: tasks.Task, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    return np.stack([(task.phi((x + h * e)[None])[0] - task.phi((x - h * e)[None])[0])
                     / (2 * h) for e in np.eye(x.size)], axis=1)


@pytest.mark.parametrize('compiled', [True, False])
def test_orientation_feature_is_zero_at_the_target_and_its_jacobian_exact(compiled: bool
                                                                          ) -> None:
    task = ur5_reach(target_orientation=DOWN, compiled=compiled)
    n, i = 6, task.target_orientation_index
    assert i == 15 and task.nphi == 24 and task.target_orientation == DOWN
    goal = np.concatenate([task.zT_target[:n], np.zeros(n)])
    np.testing.assert_allclose(task.phi(goal[None])[0][i:], task.zT_target[i:], atol=1e-12)
    np.testing.assert_allclose(task.zT_target[i:] * np.sqrt(2.0),
                               np.diag([1.0, -1.0, -1.0]).ravel(order='F'), atol=1e-12)
    rng = np.random.default_rng(3)
    for x in (goal, np.concatenate([rng.uniform(-2, 2, n), rng.normal(size=n)])):
        if compiled:
            c = task.compiled
            y, J = np.empty(task.nphi), np.empty((task.nphi, 2 * n))
            c.features_jacobian(c.params, x, y, J)
        else:
            J = task.phi.__self__.phi_jacobian(x)  # PinocchioModel's analytical Jacobian
        np.testing.assert_allclose(J, _fd_jacobian(task, x), rtol=0, atol=1e-8)


def test_orientation_feature_paths_agree_and_shipped_tasks_have_none() -> None:
    compiled, plain = (ur5_reach(orientation_weight=5.0, compiled=c) for c in (True, False))
    x, _ = random_batch(6, 6, 7, seed=11)
    np.testing.assert_allclose(compiled.phi(x), plain.phi(x), rtol=0, atol=1e-12)
    assert compiled.target_orientation is None and compiled.Q[15, 15] == 0.0
    assert compiled.cost_weights.orientation_weight == 5.0
    shipped = ur5_reach()
    assert shipped.nphi == 15 and shipped.target_orientation_index is None
    assert double_pendulum().nphi == 7


def test_ur5_reach_with_an_orientation_target_reaches_it() -> None:
    from i2c_ros.tasks.robots.kinematics import frame_pose, quaternion_matrix, rotation_angle

    task = ur5_reach(target_orientation=DOWN)
    assert task.Q[15, 15] == pytest.approx(1e4 * 0.1)  # the default per position_weight
    start = rotation_angle(frame_pose(task, task.x0[:6])[1], quaternion_matrix(DOWN))
    sol = I2C(task, inference='linearize', mode='feedback').solve(iterations=40)
    p, R = frame_pose(task, sol.state_mean[-1, :6])
    assert start > 1.0
    assert rotation_angle(R, quaternion_matrix(DOWN)) < 0.05
    assert np.linalg.norm(p - task.zT_target[12:15]) < 0.01


@pytest.mark.parametrize('kwargs,expected', [
    (dict(target_orientation=(1.0, 1.0, 0.0, 0.0)), 'unit quaternion'),
    (dict(target_orientation=(np.nan, 0.0, 0.0, 1.0)), 'unit quaternion'),
    (dict(orientation_weight=-1.0), 'orientation_weight must be finite and >= 0'),
    (dict(frame='', target_position=None, orientation_weight=1.0), 'end-effector frame'),
])
def test_orientation_arguments_are_checked(kwargs: dict[str, object], expected: str) -> None:
    with pytest.raises(TaskError) as error:
        ur5_reach(**kwargs)
    assert expected in _one_line(error)


def test_validation_checks_the_goal_fields() -> None:
    from dataclasses import replace

    from i2c_ros.tasks.validation import validate_task

    task = ur5_reach(orientation_weight=1.0)
    validate_task(task)
    for changes, expected in (
            (dict(target_orientation=(1.0, 1.0, 0.0, 0.0)), 'target_orientation must be'),
            (dict(target_orientation_index=20), 'must leave nine entries of phi (0..15)'),
            (dict(position_limits=((1.0, 0.0),) * 6), 'position_limits must be one'),
            (dict(goal_joints=(('elbow_joint', 2, 40),)), "indices of 'elbow_joint'")):
        with pytest.raises(TaskError) as error:
            validate_task(replace(task, **changes))
        assert expected in _one_line(error)
