"""The run's animation: its frame count, size and bytes, read back with Pillow from bags.

The bags are written by a third-party writer (``mcap_ros2``, :mod:`bag_writer`) with
states made by hand, so where the arm, the pole and the cart are is known; the GIF is
read back and its pixels are checked against forward kinematics.
"""
from __future__ import annotations

import io
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from bag_writer import write_bag
from PIL import Image

from i2c_ros import tasks
from i2c_ros.analysis import animation
from i2c_ros.analysis.analyze import analyze_bag
from i2c_ros.analysis.animation import (
    HEIGHT,
    MAX_BYTES,
    MAX_FRAMES,
    PALETTE,
    WIDTH,
    AnimationError,
    animation_gif,
    encode_gif,
    frame_indices,
    write_beside,
)

ROOT = Path(__file__).resolve().parents[2]


def _header(t: float) -> dict:
    ns = int(1e9 + t * 1e9)
    return {'stamp': {'sec': ns // 10**9, 'nanosec': ns % 10**9}, 'frame_id': ''}


def _state_bag(path: Path, task: tasks.Task, positions: np.ndarray, extra=()) -> Path:
    """A bag of the task's states at its ``dt`` (``positions``: ``(k, joints)``)."""
    events = [(i * task.dt, 'state', 'sensor_msgs/msg/JointState', {
        'header': _header(i * task.dt), 'name': list(task.joint_names),
        'position': [float(v) for v in q], 'velocity': [0.0] * len(q), 'effort': []})
        for i, q in enumerate(positions)]
    events = sorted([*events, *extra], key=lambda e: e[0])
    write_bag(path, events, {'task': f'"{task.name}"'})
    return path


def frame_count(gif: bytes | Path) -> int:
    """The frames of a GIF (its bytes or its file), as Pillow reads it back."""
    count: int = getattr(Image.open(io.BytesIO(gif) if isinstance(gif, bytes) else gif),
                         'n_frames', 1)
    return count


def _frames(data: bytes) -> list[np.ndarray]:
    """Every frame of a GIF as RGB arrays."""
    gif = Image.open(io.BytesIO(data))
    out = []
    for k in range(frame_count(data)):
        gif.seek(k)
        out.append(np.asarray(gif.convert('RGB')))
    return out


def _pixels_of(frame: np.ndarray, role: str) -> np.ndarray:
    """``(k, 2)`` pixel ``(u, v)`` of the role's colour."""
    v, u = np.nonzero(np.all(frame == np.array(PALETTE[role]), axis=2))
    return np.stack([u, v], axis=1)


def test_frames_are_at_most_ten_a_second_of_plant_time_and_at_most_the_cap():
    t = np.arange(0, 1000) * 0.02  # 20 s at 50 Hz
    shown = frame_indices(t)
    assert len(shown) == 200 and shown[0] == 0 and shown[-1] == 999
    assert np.all(np.abs(np.diff(t[shown]) - 0.1) <= 0.02 + 1e-9)  # 0.1 s apart, to a state
    short = frame_indices(t[:250])  # 4.98 s: 50 frames over the run, about every fifth state
    assert len(short) == 50 and set(np.diff(short)) == {5, 6} and short[-1] == 249
    long = frame_indices(np.arange(0, 60000) * 0.002)  # 120 s: the cap, spread evenly
    assert len(long) == MAX_FRAMES and long[-1] == 59999
    assert np.ptp(np.diff(long)) <= 1
    assert len(frame_indices(np.array([3.0]))) == 1 and len(frame_indices(np.zeros(0))) == 0


def test_a_gif_over_its_byte_bound_drops_every_second_frame_until_it_fits():
    rng = np.random.default_rng(0)
    images = []
    for _ in range(8):
        image = Image.fromarray(rng.integers(0, 10, (120, 160), dtype=np.uint8), 'P')
        image.putpalette([c for rgb in PALETTE.values() for c in rgb])
        images.append(image)
    full = encode_gif(images)
    assert frame_count(full) == 8
    bound = len(full) // 3
    small = encode_gif(images, max_bytes=bound)
    assert len(small) <= bound and frame_count(small) == 2


def test_the_ur5_animation_shows_the_tool_where_forward_kinematics_puts_it(tmp_path):
    pytest.importorskip('pinocchio')
    pytest.importorskip('example_robot_data')
    from i2c_ros.analysis.scene import scene_of
    from i2c_ros.tasks.robots.kinematics import frame_pose

    task = tasks.make('ur5_reach')
    q0, q1 = task.x0[:6], task.x0[:6] + np.array([0.6, 0.3, -0.4, 0.2, 0.5, 0.0])
    s = np.clip(np.arange(1000) * task.dt / 10.0, 0.0, 1.0)[:, None]  # 20 s, still after 10
    goal = (5.0, 'goal_pose', 'geometry_msgs/msg/PoseStamped', {
        'header': _header(5.0), 'pose': {'position': {'x': 0.4, 'y': 0.3, 'z': 0.4},
                                         'orientation': {'x': 0.0, 'y': 0.0, 'z': 0.0,
                                                         'w': 0.0}}})  # position only
    bag = _state_bag(tmp_path / 'reach.mcap', task, q0 + s * (q1 - q0), [goal])
    analysis = analyze_bag(bag)
    assert len(analysis.summary['goals']) == 1
    path, data = write_beside(analysis, tmp_path / 'out')
    assert path == tmp_path / 'out' / 'reach.gif' and path.read_bytes() == data
    assert frame_count(path) == 200  # 20 s at 10 frames a second
    assert Image.open(path).size == (WIDTH, HEIGHT)
    assert path.stat().st_size <= MAX_BYTES
    last = _frames(data)[-1]
    # where FK puts the tool in the last state, projected by the animation's two views
    series = analysis.series
    shown = series.states[frame_indices(series.state_t_plant)]
    scene = scene_of(task, shown, analysis.summary['goals'])
    views = animation.fit_views(scene.layout(WIDTH, HEIGHT, animation.CAPTION), scene.extent())
    assert [v.axes for v in views] == [(0, 2), (0, 1)]
    tool = frame_pose(task, q1)[0]
    red = _pixels_of(last, 'tool')
    green = _pixels_of(last, 'goal')
    for view in views:
        u, v = view.project(tool)
        inside = red[(abs(red[:, 0] - u) <= 4.5) & (abs(red[:, 1] - v) <= 4.5)]
        assert len(inside) >= 20, (view.label, u, v)  # the tool's dot, radius 4
        gu, gv = view.project(np.array([0.4, 0.3, 0.4]))  # the active goal's cross
        assert np.any((abs(green[:, 0] - gu) <= 6.5) & (abs(green[:, 1] - gv) <= 6.5))
    assert len(red) < 150  # one dot of about 60 pixels per view: no other tool point
    first = _frames(data)[0]
    assert len(_pixels_of(first, 'goal')) == 0  # the goal came at 5 s


def test_the_pendulum_is_drawn_upright_at_theta_zero_and_the_cart_moves(tmp_path):
    pendulum = tasks.make('pendulum')
    theta = np.pi * (1.0 - np.clip(np.arange(200) * pendulum.dt / 5.0, 0.0, 1.0))
    data = animation_gif(analyze_bag(_state_bag(tmp_path / 'p.mcap', pendulum, theta[:, None])))
    frames = _frames(data)
    assert len(frames) == 100  # 10 s at 10 frames a second
    for frame, up in ((frames[0], False), (frames[-1], True)):
        tip, pivot = _pixels_of(frame, 'tool').mean(axis=0), _pixels_of(frame, 'joint').mean(0)
        assert abs(tip[0] - pivot[0]) < 1.0  # hanging down or upright: straight
        assert (tip[1] < pivot[1] - 50) if up else (tip[1] > pivot[1] + 50)
    cartpole = tasks.make('cartpole')
    steps = 500  # 2 s
    q = np.stack([np.linspace(-0.4, 0.4, steps), np.zeros(steps)], axis=1)
    cart = _frames(animation_gif(analyze_bag(_state_bag(tmp_path / 'c.mcap', cartpole, q))))
    assert len(cart) == 20
    start, end = (_pixels_of(f, 'body').mean(axis=0) for f in (cart[0], cart[-1]))
    assert end[0] - start[0] > 100 and abs(end[1] - start[1]) < 1.0


def test_a_run_too_short_to_animate_is_one_line_and_no_file(tmp_path):
    task = tasks.make('pendulum')
    bag = _state_bag(tmp_path / 'one.mcap', task, np.array([[0.1]]))
    with pytest.raises(AnimationError, match=r'too few finite recorded states \(1;'):
        animation_gif(analyze_bag(bag))
    goal_only = _state_bag(tmp_path / 'none.mcap', task, np.zeros((0, 1)), [(
        0.0, 'goal_joints', 'sensor_msgs/msg/JointState', {
            'header': _header(0.0), 'name': ['pendulum'], 'position': [0.0], 'velocity': [],
            'effort': []})])
    with pytest.raises(AnimationError, match=r'too few finite recorded states \(0;'):
        animation_gif(analyze_bag(goal_only))
    report = tmp_path / 'report.html'
    p = subprocess.run([sys.executable, '-m', 'i2c_ros.cli', 'analyze', str(bag), '--report',
                        str(report)], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    lines = [line for line in p.stderr.splitlines() if 'animation' in line]
    assert lines == ['i2c-ros analyze: warning: no animation: too few finite recorded '
                     'states (1; an animation needs 2)'], p.stderr
    assert report.exists() and not (tmp_path / 'one.gif').exists()
    assert 'id="animation"' not in report.read_text() and 'animation:' not in p.stdout


def test_analyze_writes_the_gif_beside_the_report_and_shows_it_unless_asked_not_to(tmp_path):
    task = tasks.make('pendulum')
    theta = np.linspace(np.pi, 0.0, 60)[:, None]
    bag = _state_bag(tmp_path / 'swing.mcap', task, theta)

    def analyze(*flags: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, '-m', 'i2c_ros.cli', 'analyze', str(bag),
                               *flags], cwd=ROOT, capture_output=True, text=True, timeout=120)

    report = tmp_path / 'pages' / 'swing.html'
    p = analyze('--report', str(report))
    assert p.returncode == 0, p.stderr
    gif = tmp_path / 'pages' / 'swing.gif'
    assert f'animation: {gif}' in p.stdout
    page = report.read_text()
    (b64,) = re.findall(r'<img id="animation"[^>]*src="data:image/gif;base64,([^"]*)"', page)
    import base64

    assert base64.b64decode(b64) == gif.read_bytes()
    assert frame_count(gif) == 30  # 2.95 s: 30 frames
    gif.unlink()
    p = analyze('--report', str(report), '--no-animation')
    assert p.returncode == 0 and not gif.exists() and 'id="animation"' not in report.read_text()
