"""An animation of a recorded run: a GIF drawn from its states with forward kinematics.

What a frame shows (:mod:`~i2c_ros.analysis.scene` computes it, in the base frame's
metres):

- a URDF task (one with :attr:`~i2c_ros.tasks.Task.arm`): the robot in two orthographic
  views of the base frame at one scale, front (x right, z up) and top (x right, y up), or
  one view of its plane for a flat arm (:meth:`~i2c_ros.analysis.scene.Scene.plane`): the
  links as lines between the joints' origins
  (:func:`~i2c_ros.tasks.robots.kinematics.joint_origins`, from the base's origin), the
  joints as dots, the end-effector point
  (:func:`~i2c_ros.tasks.robots.kinematics.frame_pose`) as a red dot and its path so far;
- the pendulum (``theta = 0`` upright) and the cart-pole: their pole, cart and rail, the
  pole tip's path, the upright as a grey line;
- the goals (the recorded ``goal_pose`` and ``goal_joints`` as
  :mod:`~i2c_ros.analysis.goal_track` reads them): each as a cross from its log time on,
  the active one green, earlier ones grey; a run without recorded goals shows the task's
  own Cartesian target (URDF tasks).

Bounds, so that the animation stays small beside the report:

- frames: at most :data:`FPS` per second of plant time and at most :data:`MAX_FRAMES`;
  the frame times are evenly spaced over the run, each frame the last state at or before
  its time (every k-th state). Each frame shows for :data:`FRAME_MS`, so a run longer than
  ``MAX_FRAMES / FPS`` seconds plays faster than real time (the caption gives plant time);
- size: :data:`WIDTH` x :data:`HEIGHT` pixels, a fixed palette of ten colours;
- bytes: at most :data:`MAX_BYTES`; a larger GIF is written again with every second frame.

The states are the analysis's decimated series (:class:`~i2c_ros.analysis.result.Series`,
evenly spread over the run), so no second pass over the bag is needed. Frames are drawn
with ``PIL.ImageDraw`` on palette images (Pillow, matplotlib's own dependency), the parts
every frame shares drawn once: far cheaper than a matplotlib figure per frame.
``render=True`` takes the frames from MuJoCo's offscreen renderer instead
(:mod:`~i2c_ros.analysis.mujoco_render`: the robot's own bodies, without the path and the
goals), where it can; where it cannot, one line says why and the drawing is used.
"""
from __future__ import annotations

import io
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, ImageDraw

from i2c_ros.analysis.result import Analysis
from i2c_ros.analysis.scene import Frame, Scene, SceneError, View, scene_of

Array = np.ndarray
FPS = 10.0
"""Frames per second of plant time, at most."""
MAX_FRAMES = 200
"""Frames of one animation, at most."""
FRAME_MS = 100
"""How long each frame shows (ms)."""
WIDTH, HEIGHT = 640, 344
"""The animation's size in pixels."""
CAPTION = 24
"""The caption band's height above the views (pixels)."""
MAX_BYTES = 2 * 2 ** 20
"""The GIF's size, at most (bytes)."""
MIN_STATES = 2
"""The states a run needs for an animation."""

PALETTE = {'background': (255, 255, 255), 'text': (60, 60, 60), 'static': (200, 200, 200),
           'link': (31, 119, 180), 'joint': (20, 20, 20), 'path': (255, 127, 14),
           'tool': (214, 39, 40), 'goal': (44, 160, 44), 'past_goal': (150, 150, 150),
           'body': (174, 199, 232)}
"""The colours by role; a pixel's palette index is the role's position here."""
COLOUR = {role: i for i, role in enumerate(PALETTE)}


class AnimationError(ValueError):
    """A run that cannot be animated (too few states, no drawing for its task): one line."""


def frame_indices(t: Array, fps: float = FPS, max_frames: int = MAX_FRAMES) -> Array:
    """The states shown (module docstring): indices into ``t`` (plant s, non-decreasing).

    ``n = min(max_frames, floor(span * fps) + 1)`` frame times from the first state's to
    the last's, each frame the last state at or before its time.
    """
    t = np.asarray(t, dtype=float)
    if t.size == 0:
        return np.zeros(0, dtype=int)
    span = float(t[-1] - t[0])
    count = max(1, min(max_frames, int(np.floor(span * fps + 1e-9)) + 1))
    times = t[0] + np.linspace(0.0, span, count) if count > 1 else t[:1]
    return np.clip(np.searchsorted(t, times, side='right') - 1, 0, t.size - 1)


def fit_views(views: list[View], points: Array, margin: int = 16) -> list[View]:
    """The views centred on ``points`` (``(k, 3)``, metres) at one scale that shows them all."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    extent = np.maximum(hi - lo, 0.05)
    scale = min(min((v.width - 2 * margin) / extent[v.axes[0]],
                    (v.height - 2 * margin) / extent[v.axes[1]]) for v in views)
    centre = (lo + hi) / 2.0
    return [v.fitted((float(centre[v.axes[0]]), float(centre[v.axes[1]])), scale)
            for v in views]


def _pixels(view: View, points: Array) -> list[Any]:
    """``points`` (``(..., 3)``) projected, as nested lists of ``(u, v)`` for ImageDraw."""
    pixels: list[Any] = view.project(points).tolist()
    return pixels


def _draw_backdrop(draw: ImageDraw.ImageDraw, view: View, scene: Scene) -> None:
    """What every frame of a view shares: its border, label and the fixed lines."""
    draw.rectangle([view.left, view.top, view.left + view.width - 1,
                    view.top + view.height - 1], outline=COLOUR['static'])
    draw.text((view.left + 6, view.top + 4), view.label, fill=COLOUR['text'])
    for line in _pixels(view, scene.statics):
        draw.line([tuple(p) for p in line], fill=COLOUR['static'], width=1)


def _dots(draw: ImageDraw.ImageDraw, points: list[Any], radius: int, colour: int) -> None:
    for u, v in points:
        draw.ellipse([u - radius, v - radius, u + radius, v + radius], fill=colour)


def _crosses(draw: ImageDraw.ImageDraw, points: list[Any], colour: int) -> None:
    for u, v in points:
        draw.line([(u - 6, v - 6), (u + 6, v + 6)], fill=colour, width=2)
        draw.line([(u - 6, v + 6), (u + 6, v - 6)], fill=colour, width=2)


def _draw_view(draw: ImageDraw.ImageDraw, view: View, scene: Scene, k: int,
               active: int | None, path: list[Any]) -> None:
    """One view of frame ``k`` (``active``: its goal; ``path``: the tool's, pixels)."""
    frame: Frame = scene.frames[k]
    if active is not None:
        goals = _pixels(view, np.stack([p for _, p in scene.goals[:active + 1]]))
        _crosses(draw, goals[:-1], COLOUR['past_goal'])
        _crosses(draw, goals[-1:], COLOUR['goal'])
    for polygon in _pixels(view, frame.polygons):
        draw.polygon([tuple(p) for p in polygon], fill=COLOUR['body'], outline=COLOUR['link'])
    if k > 0:
        draw.line([tuple(p) for p in path[:k + 1]], fill=COLOUR['path'], width=1)
    for a, b in _pixels(view, frame.segments):
        draw.line([tuple(a), tuple(b)], fill=COLOUR['link'], width=3)
    _dots(draw, _pixels(view, frame.joints), 3, COLOUR['joint'])
    _dots(draw, _pixels(view, frame.tool[None]), 4, COLOUR['tool'])


def _palette() -> list[int]:
    return [c for rgb in PALETTE.values() for c in rgb]


def draw_frames(scene: Scene, views: list[View], t_log: Array, t_plant: Array,
                title: str) -> list[Image.Image]:
    """The palette images of the scene's frames (``t_log``, ``t_plant``: each frame's times)."""
    backdrop = Image.new('P', (WIDTH, HEIGHT), COLOUR['background'])
    backdrop.putpalette(_palette())
    for view in views:
        _draw_backdrop(ImageDraw.Draw(backdrop), view, scene)
    tool = np.stack([f.tool for f in scene.frames])
    paths = [_pixels(view, tool) for view in views]
    images = []
    for k in range(len(scene.frames)):
        image = backdrop.copy()
        draw = ImageDraw.Draw(image)
        draw.text((8, 6), f'{title}   t = {t_plant[k] - t_plant[0]:6.2f} s (plant time)',
                  fill=COLOUR['text'])
        active = scene.active_goal(float(t_log[k]))
        for view, path in zip(views, paths):
            _draw_view(draw, view, scene, k, active, path)
        images.append(image)
    return images


def encode_gif(images: list[Image.Image], max_bytes: int = MAX_BYTES) -> bytes:
    """The GIF of ``images`` (:data:`FRAME_MS` each, looping), halved until within ``max_bytes``."""
    while True:
        buffer = io.BytesIO()
        images[0].save(buffer, format='GIF', save_all=True, append_images=images[1:],
                       duration=FRAME_MS, loop=0)
        data = buffer.getvalue()
        if len(data) <= max_bytes or len(images) == 1:
            return data
        images = images[::2]


def _states(analysis: Analysis) -> tuple[Array, Array, Array]:
    """The finite decimated states with their log and plant times; too few: one line."""
    series = analysis.series
    states = np.asarray(series.states, dtype=float)
    t_log = np.asarray(series.state_t, dtype=float)
    t_plant = np.asarray(series.state_t_plant, dtype=float)
    if states.ndim != 2 or len(states) != len(t_log) or len(t_plant) != len(t_log):
        states, t_log, t_plant = np.zeros((0, 0)), np.zeros(0), np.zeros(0)
    keep = np.all(np.isfinite(states), axis=1) if states.size else np.zeros(0, dtype=bool)
    if int(keep.sum()) < MIN_STATES:
        raise AnimationError(f'no animation: too few finite recorded states '
                             f'({int(keep.sum())}; an animation needs {MIN_STATES})')
    return states[keep], t_log[keep], t_plant[keep]


def animation_gif(analysis: Analysis, render: bool = False,
                  warn: Callable[[str], None] | None = None) -> bytes:
    """The GIF of the run (module docstring); a run it cannot animate: :class:`AnimationError`."""
    task = analysis.task
    if task is None:
        raise AnimationError('no animation: the task of the run is not known (--task)')
    states, t_log, t_plant = _states(analysis)
    shown = frame_indices(t_plant)
    states, t_log, t_plant = states[shown], t_log[shown], t_plant[shown]
    if render:
        from i2c_ros.analysis.mujoco_render import RenderError, mujoco_frames

        try:
            return encode_gif(mujoco_frames(task, states, t_plant, WIDTH, HEIGHT))
        except RenderError as error:
            (warn or (lambda _: None))(f'{error}; the animation is drawn instead')
    try:
        scene = scene_of(task, states, analysis.summary.get('goals') or [])
    except SceneError as error:
        raise AnimationError(f'no animation: {error}') from None
    views = fit_views(scene.layout(WIDTH, HEIGHT, CAPTION), scene.extent())
    return encode_gif(draw_frames(scene, views, t_log, t_plant, task.name))


def animation_path(analysis: Analysis, directory: str | os.PathLike[str]) -> Path:
    """``<bag stem>.gif`` in ``directory`` (the stem of the bag's file or directory)."""
    bag = Path(str(analysis.summary.get('bag') or 'run'))
    return Path(directory) / f'{bag.stem if bag.suffix == ".mcap" else bag.name}.gif'


def write_animation(analysis: Analysis, path: str | os.PathLike[str], render: bool = False,
                    warn: Callable[[str], None] | None = None) -> bytes:
    """Write :func:`animation_gif` to ``path`` and return it (nothing written on error)."""
    data = animation_gif(analysis, render=render, warn=warn)
    out = Path(path)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(data)
    except OSError as err:
        raise AnimationError(f'cannot write the animation {out}: {err.strerror or err}') from None
    return data


def write_beside(analysis: Analysis, directory: str | os.PathLike[str], render: bool = False,
                 warn: Callable[[str], None] | None = None) -> tuple[Path | None, bytes | None]:
    """Write :func:`animation_path`; return it and the GIF, or ``(None, None)``.

    A run it cannot animate is one line to ``warn`` (a report without its animation is
    still a report).
    """
    say = warn or (lambda _: None)
    path = animation_path(analysis, directory)
    try:
        return path, write_animation(analysis, path, render, say)
    except AnimationError as error:
        say(str(error))
        return None, None


__all__ = ['AnimationError', 'FPS', 'FRAME_MS', 'HEIGHT', 'MAX_BYTES', 'MAX_FRAMES',
           'MIN_STATES', 'WIDTH', 'animation_gif', 'animation_path', 'draw_frames', 'encode_gif',
           'fit_views', 'frame_indices', 'write_animation', 'write_beside']
