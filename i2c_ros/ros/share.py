"""Where the shipped files are: installed share directory or the source tree."""
from __future__ import annotations

import sys
from pathlib import Path

PACKAGE = 'i2c_ros'
GOALS_SUFFIX = '_goals'
"""``config/<robot>_goals.yaml`` is a goal sequence (``i2c-ros demo --goals``), no task's
parameter file."""


def share_dirs() -> list[Path]:
    """Candidate share directories, most specific first."""
    dirs = []
    try:
        from ament_index_python.packages import get_package_share_directory

        dirs.append(Path(get_package_share_directory(PACKAGE)))
    except Exception:  # noqa: BLE001 - no ament index: not an installed ROS package
        pass
    dirs.append(Path(sys.prefix) / 'share' / PACKAGE)
    dirs.append(Path(__file__).resolve().parents[2])
    return dirs


def config_path(task: str) -> Path:
    """The shipped parameter file of a task (``config/<task>.yaml``)."""
    for d in share_dirs():
        path = d / 'config' / f'{task}.yaml'
        if path.is_file():
            return path
    raise FileNotFoundError(f'no shipped config for task {task!r}')


def shipped_tasks() -> list[str]:
    """The tasks with a shipped parameter file (each a ``config_path`` finds), sorted.

    The goal sequences (:data:`GOALS_SUFFIX`) beside them are not tasks.
    """
    return sorted({path.stem for d in share_dirs() for path in (d / 'config').glob('*.yaml')
                   if not path.stem.endswith(GOALS_SUFFIX)})
