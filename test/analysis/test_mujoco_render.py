"""The animation from MuJoCo's renderer, and one line and the drawing where it cannot render."""
from __future__ import annotations

import io
import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from i2c_ros import tasks
from i2c_ros.analysis import mujoco_render
from i2c_ros.analysis.animation import HEIGHT, WIDTH, animation_gif
from i2c_ros.analysis.mujoco_render import RenderError, mujoco_frames
from i2c_ros.analysis.result import Analysis, Series


def _swing(n: int = 30) -> Analysis:
    task = tasks.make('pendulum')
    t = np.arange(n) * task.dt
    states = np.stack([np.linspace(np.pi, 0.0, n), np.zeros(n)], axis=1)
    return Analysis(summary={'bag': 'swing.mcap'}, task=task,
                    series=Series(state_t=t, states=states, state_t_plant=t))


def test_where_mujoco_cannot_render_one_line_says_so_and_the_frames_are_drawn(monkeypatch):
    mj = pytest.importorskip('mujoco')

    def no_context(*args, **kwargs):
        raise RuntimeError('no OpenGL context could be made\nsecond line')

    monkeypatch.setattr(mj, 'Renderer', no_context)
    monkeypatch.setenv('MUJOCO_GL', 'osmesa')
    lines: list[str] = []
    drawn = animation_gif(_swing())
    assert animation_gif(_swing(), render=True, warn=lines.append) == drawn
    assert lines == ['MuJoCo cannot render offscreen with MUJOCO_GL=osmesa (no OpenGL context '
                     'could be made); try MUJOCO_GL=egl; the animation is drawn instead']
    monkeypatch.delenv('MUJOCO_GL')
    with pytest.raises(RenderError, match=r'with glfw \(MUJOCO_GL unset\).*egl or MUJOCO_GL=osm'):
        mujoco_frames(tasks.make('pendulum'), np.zeros((1, 2)), np.zeros(1), 64, 48)


def test_without_a_mujoco_model_the_frames_are_drawn():
    lines: list[str] = []
    analysis = _swing()
    analysis.task = tasks.make('linear_covariance')
    analysis.series.states = np.zeros((30, 2))
    with pytest.raises(ValueError, match='no drawing'):
        animation_gif(analysis, render=True, warn=lines.append)
    assert len(lines) == 1 and lines[0].startswith('MuJoCo cannot render linear_covariance: ')


@pytest.mark.skipif(os.environ.get('MUJOCO_GL') not in ('egl', 'osmesa'),
                    reason='offscreen rendering needs MUJOCO_GL=egl or osmesa')
def test_mujoco_renders_the_frames_where_it_can():
    pytest.importorskip('mujoco')
    lines: list[str] = []
    data = animation_gif(_swing(), render=True, warn=lines.append)
    assert lines == []
    gif = Image.open(io.BytesIO(data))
    assert getattr(gif, 'n_frames', 1) == 15 and gif.size == (WIDTH, HEIGHT)
    frames = mujoco_frames(tasks.make('pendulum'), np.array([[0.0, 0.0], [np.pi, 0.0]]),
                           np.zeros(2), 160, 120)
    up, down = (np.asarray(f.convert('L'), dtype=float) for f in frames)
    assert np.abs(up - down).mean() > 1.0  # the pole moved between the two states
    assert mujoco_render.COLOURS >= len(frames[0].getcolors(256) or [])


def test_the_renderer_test_runs_with_egl_where_the_machine_has_it():
    """Without ``MUJOCO_GL`` in the environment, the test above in a process with ``egl``
    (skipped only where no EGL context can be made)."""
    pytest.importorskip('mujoco')
    if os.environ.get('MUJOCO_GL') in ('egl', 'osmesa'):
        pytest.skip('MUJOCO_GL is set: the test above ran with it')
    env = {**os.environ, 'MUJOCO_GL': 'egl'}
    probe = subprocess.run([sys.executable, '-c', 'import mujoco; '
                            'mujoco.GLContext(64, 64).make_current()'],
                           env=env, capture_output=True, text=True, timeout=120)
    if probe.returncode != 0:
        pytest.skip('no EGL context on this machine: ' + (probe.stderr.strip().splitlines()
                                                           or ['?'])[-1])
    out = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider',
                          f'{__file__}::test_mujoco_renders_the_frames_where_it_can'],
                         env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and '1 passed' in out.stdout, out.stdout[-2000:]


def test_a_frame_that_fails_to_render_is_one_line_and_the_renderer_is_closed(monkeypatch):
    mj = pytest.importorskip('mujoco')
    closed = []

    class LostContext:
        def __init__(self, *args: object) -> None:
            pass

        def update_scene(self, *args: object) -> None:
            raise RuntimeError('context lost ' + 'x' * 300 + '\nsecond line')

        def close(self) -> None:
            closed.append(True)

    monkeypatch.setattr(mj, 'Renderer', LostContext)
    with pytest.raises(RenderError) as raised:
        mujoco_frames(tasks.make('pendulum'), np.zeros((2, 2)), np.zeros(2), 64, 48)
    message = str(raised.value)
    assert message == 'MuJoCo failed to render a frame (context lost...)'  # cut at a word
    assert closed == [True]
