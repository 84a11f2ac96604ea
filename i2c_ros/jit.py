"""Numba set-up for the compiled solver: one decorator and a cache that always works.

Every compiled kernel of the package is decorated with :func:`kernel`
(``numba.njit(cache=True, nogil=True)``) or, when it allocates nothing, :func:`leaf`
(the same without reference counting): ``nogil`` lets the ROS planner node solve in
one thread while another one publishes commands (method page section 9 on speed), and
``cache`` keeps the machine code between runs so that a node does not stall for the
compilation. Numba stores that code next to the sources (``__pycache__``) and otherwise
in ``~/.cache/numba``; when neither is writable (a read-only install run by a user
without a home directory) it would refuse to import. Importing this module first picks a
writable directory: an existing ``NUMBA_CACHE_DIR`` is kept; else the in-tree cache when
the package directory is writable; else ``$XDG_CACHE_HOME/i2c_ros/numba`` (default
``~/.cache/i2c_ros/numba``); else ``<tmp>/i2c_ros-numba-<uid>``.
"""
from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent


def _writable(path: Path) -> bool:
    """Whether files can be created in ``path`` (made if missing)."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
    except OSError:
        return False
    return True


def user_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/i2c_ros/numba``, default ``~/.cache/i2c_ros/numba``."""
    base = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache')
    return Path(base) / 'i2c_ros' / 'numba'


def choose_cache_dir(package_dir: Path = PACKAGE_DIR) -> Path | None:
    """The directory for ``NUMBA_CACHE_DIR``, or ``None`` to keep numba's in-tree cache."""
    if os.environ.get('NUMBA_CACHE_DIR'):
        return Path(os.environ['NUMBA_CACHE_DIR'])
    if _writable(package_dir / '__pycache__'):
        return None
    user = user_cache_dir()
    if _writable(user):
        return user
    uid = os.getuid() if hasattr(os, 'getuid') else 0
    return Path(tempfile.gettempdir()) / f'i2c_ros-numba-{uid}'


def configure_cache() -> Path | None:
    """Set ``NUMBA_CACHE_DIR`` when needed (before any kernel is decorated); returns it."""
    chosen = choose_cache_dir()
    if chosen is not None and os.environ.get('NUMBA_CACHE_DIR') != str(chosen):
        os.environ['NUMBA_CACHE_DIR'] = str(chosen)
        from numba.core import config

        config.reload_config()
    return chosen


CACHE_DIR = configure_cache()


def _options() -> dict[str, object]:
    return {'cache': True, 'nogil': True, 'error_model': 'numpy'}


def kernel(fn: Callable) -> Callable:
    """Compile ``fn`` in nopython mode, GIL released, machine code cached on disk.

    ``error_model='numpy'``: a float division by zero gives ``inf``/``nan`` (caught by the
    solver's finiteness checks) instead of a branch to raise ``ZeroDivisionError``.
    """
    from numba import njit

    return njit(**_options())(fn)


def _nrt_option_available() -> bool:
    try:
        from numba.core.cpu import CPUTargetOptions
    except ImportError:
        return False
    return hasattr(CPUTargetOptions, '_nrt')


def leaf(fn: Callable) -> Callable:
    """:func:`kernel` for code that allocates nothing: compiled without reference counting.

    The per-step kernels take many arrays (and views of work buffers); with numba's
    runtime every call pays atomic reference-count updates on each of them, which is
    most of the cost of a small kernel. Without the runtime (numba's ``_nrt=False``,
    used when this numba offers it) such a kernel cannot allocate arrays, which the
    compiler enforces; callers own every buffer.
    """
    from numba import njit

    options = _options()
    if _nrt_option_available():
        options['_nrt'] = False
    return njit(**options)(fn)


def cache_location() -> str:
    """Where the compiled kernels are cached (for diagnostics and the benchmark report)."""
    return str(CACHE_DIR) if CACHE_DIR is not None else str(PACKAGE_DIR / '**' / '__pycache__')
