"""MuJoCo, imported where it is asked for, and the one error type of the engines.

MuJoCo is an optional extra (``pip install i2c_ros[mujoco]``, requirements/mujoco.txt):
the package imports and its default paths run without it, and asking for a MuJoCo plant
without it installed is one readable line (:class:`PlantError`), not a traceback.
"""
from __future__ import annotations

from typing import Any

from i2c_ros.tasks.validation import TaskError

MUJOCO_REQUIREMENT = 'mujoco==4.0.0'


class PlantError(TaskError):
    """A plant that cannot be built or stepped, said in one line (a usage error)."""


def mujoco() -> Any:
    """The ``mujoco`` module, or :class:`PlantError` saying how to install it."""
    try:
        import mujoco as mj  # type: ignore[import-untyped]
    except ImportError as error:
        raise PlantError(f'the MuJoCo plant needs MuJoCo (pip install {MUJOCO_REQUIREMENT}, '
                         f"or pip install 'i2c_ros[mujoco]'): {error}") from None
    return mj


def first_line(error: BaseException) -> str:
    """The first non-blank line of an error's message (MuJoCo's run over several)."""
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    return lines[0] if lines else type(error).__name__
