"""The animation's frames from MuJoCo's offscreen renderer, where it can render.

The MuJoCo model is the plant's (:func:`~i2c_ros.engines.mujoco_plant.mujoco_plant` of
the run's task: the same URDF, or the toys' MJCF); each shown state is written into its
``qpos`` and ``qvel`` and rendered by ``mujoco.Renderer`` through MuJoCo's default free
camera (the whole model in view), with a brighter headlight than MuJoCo's default (the
models carry no lights). The caption (plant time) is written on each image, which is then
reduced to the first frame's 64-colour palette. Offscreen rendering needs an OpenGL
back-end: ``MUJOCO_GL=egl`` (a GPU or Mesa's EGL) or ``MUJOCO_GL=osmesa``; where there is
none, or MuJoCo is not installed, the failure is one :class:`RenderError` line.
"""
from __future__ import annotations

import os
import warnings
from typing import Any

import numpy as np
from PIL import Image, ImageDraw

from i2c_ros.engines.mujoco_import import PlantError, first_line, mujoco
from i2c_ros.tasks.task import Task

Array = np.ndarray
COLOURS = 64
"""The GIF palette's colours (taken from the first rendered frame)."""
OFFSCREEN = ('egl', 'osmesa')
"""MuJoCo's offscreen OpenGL back-ends (``MUJOCO_GL``) on Linux."""
REASON_CHARS = 200
"""How much of the back-end's error the one line keeps."""


class RenderError(RuntimeError):
    """MuJoCo cannot render here (not installed, no offscreen OpenGL, a model it refuses)."""


def _shortened(text: str) -> str:
    """``text`` cut to :data:`REASON_CHARS` at a word, marked ``...`` where cut."""
    if len(text) <= REASON_CHARS:
        return text
    return text[:REASON_CHARS].rsplit(' ', 1)[0] + '...'


def _renderer(model: Any, width: int, height: int) -> Any:
    """MuJoCo's offscreen renderer, or :class:`RenderError` naming the back-end tried."""
    mj = mujoco()
    chosen = os.environ.get('MUJOCO_GL', '').strip().lower()
    backend = f'MUJOCO_GL={chosen}' if chosen else 'glfw (MUJOCO_GL unset)'
    others = ' or '.join(f'MUJOCO_GL={b}' for b in OFFSCREEN if b != chosen)
    model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), width)
    model.vis.global_.offheight = max(int(model.vis.global_.offheight), height)
    model.vis.headlight.ambient[:] = 0.45
    model.vis.headlight.diffuse[:] = 0.75
    try:
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')  # glfw warns before it fails: the error says it
            return mj.Renderer(model, height, width)
    except Exception as error:  # noqa: BLE001 - each GL back-end fails in its own way
        reason = _shortened(first_line(error).split('. ')[0])
        raise RenderError(f'MuJoCo cannot render offscreen with {backend} ({reason}); '
                          f'try {others}') from None


def mujoco_frames(task: Task, states: Array, t_plant: Array, width: int,
                  height: int) -> list[Image.Image]:
    """The rendered palette images of ``states`` (``(k, nx)``; ``t_plant``: their plant times)."""
    from i2c_ros.engines.mujoco_plant import mujoco_plant

    try:
        plant = mujoco_plant(task, noise=False)
    except PlantError as error:
        raise RenderError(f'MuJoCo cannot render {task.name}: {error}') from None
    renderer = _renderer(plant.model, width, height)
    try:
        rendered = _render(plant, renderer, states)
    except Exception as error:  # noqa: BLE001 - a GL context can fail after it was made
        raise RenderError(f'MuJoCo failed to render a frame ({_shortened(first_line(error))})'
                          ) from None
    finally:
        renderer.close()
    images: list[Image.Image] = []
    for image, t in zip(rendered, t_plant):
        ImageDraw.Draw(image).text(
            (8, 6), f'{task.name}   t = {t - t_plant[0]:6.2f} s (plant time, MuJoCo)',
            fill=(255, 255, 255))
        images.append(image.quantize(colors=COLOURS) if not images
                      else image.quantize(palette=images[0]))
    return images


def _render(plant: Any, renderer: Any, states: Array) -> list[Image.Image]:
    """Each state rendered through MuJoCo's default free camera (RGB images)."""
    mj = plant.mj
    camera = mj.MjvCamera()
    mj.mjv_defaultFreeCamera(plant.model, camera)
    out = []
    for x in states:
        plant.set_state(x)
        mj.mj_forward(plant.model, plant.data)
        renderer.update_scene(plant.data, camera)
        out.append(Image.fromarray(renderer.render()))
    return out


__all__ = ['COLOURS', 'RenderError', 'mujoco_frames']
