"""Numba set-up for the compiled solver: four decorators and a cache that always works.

Every compiled kernel of the package is decorated with :func:`kernel`
(``numba.njit(cache=True, nogil=True)``) or, when it allocates nothing, :func:`leaf`
(the same without reference counting); :func:`inline` marks a helper inlined into its
callers; :func:`entry` makes a kernel whose leading arguments are first-class functions
(a task's compiled model), compiled once for all.
``nogil`` lets the ROS planner node solve in one thread while another one publishes
commands (method section 9 on speed), and ``cache`` keeps the machine code between
runs so that a node does not stall for the compilation. Numba stores that code next to
the sources (``__pycache__``) and otherwise in ``~/.cache/numba``; when neither is
writable (a read-only install run by a user without a home directory) it would refuse to
import. :func:`setup` picks a writable directory: an existing ``NUMBA_CACHE_DIR`` is
kept; else the in-tree cache when the package directory is writable; else
``$XDG_CACHE_HOME/i2c_ros/numba/<key>`` (default ``~/.cache/i2c_ros/numba/<key>``,
``<key>`` from the package's path); else ``<tmp>/i2c_ros-numba-<uid>/<key>``. It also
drops cached code compiled from older kernel sources (:func:`drop_stale_cache`), makes
numba's cache files safe for processes that compile at the same time
(:func:`lock_cache_files`) and silences numba's warning about first-class function types
(:func:`entry` relies on them).

Importing this module only defines things. :func:`setup` runs once per process, before
the first kernel is decorated (numba fixes a kernel's cache directory when it is
decorated): the entry points call it first (the console script, the nodes' start-up in
:mod:`i2c_ros.ros.node_main`, the ``python -m`` modules that compile, the test suite's
``conftest.py``), and every decorator here calls it too, so that library use without an
entry point (``from i2c_ros import I2C`` in a notebook) gets the same cache.
"""
from __future__ import annotations

import functools
import hashlib
import os
import re
import tempfile
import threading
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar, cast

PACKAGE_DIR = Path(__file__).resolve().parents[1]
FINGERPRINT_FILE = 'i2c_ros-kernels.sha256'
_KERNEL_IMPORT = re.compile(
    r'^(from i2c_ros\.numerics\.jit import|from numba import|import numba)', re.M)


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
    """The directory for ``NUMBA_CACHE_DIR``, or ``None`` to keep numba's in-tree cache.

    Fallback directories end in a key of the package's path, so that two installed copies
    (each with its own fingerprint, :func:`drop_stale_cache`) do not evict each other.
    """
    if os.environ.get('NUMBA_CACHE_DIR'):
        return Path(os.environ['NUMBA_CACHE_DIR'])
    if _writable(package_dir / '__pycache__'):
        return None
    key = hashlib.sha256(str(package_dir).encode()).hexdigest()[:12]
    user = user_cache_dir() / key
    if _writable(user):
        return user
    uid = os.getuid() if hasattr(os, 'getuid') else 0
    return Path(tempfile.gettempdir()) / f'i2c_ros-numba-{uid}' / key


def kernel_sources(package_dir: Path = PACKAGE_DIR) -> list[Path]:
    """The package's modules with compiled code (importing numba or this module at the top)."""
    found = []
    for path in sorted(package_dir.rglob('*.py')):
        try:
            text = path.read_text(encoding='utf-8', errors='replace')
        except OSError:
            continue
        if path.name == 'jit.py' or _KERNEL_IMPORT.search(text):
            found.append(path)
    return found


def fingerprint(package_dir: Path = PACKAGE_DIR) -> str:
    """SHA-256 of the kernel sources (their paths in the package and contents)."""
    digest = hashlib.sha256()
    for path in kernel_sources(package_dir):
        digest.update(str(path.relative_to(package_dir)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def drop_stale_cache(package_dir: Path = PACKAGE_DIR, cache_dir: Path | None = None) -> bool:
    """Delete cached machine code compiled from other kernel sources; True if any went.

    Numba checks only the source file of the function it loads, not those of the
    kernels compiled into it, so editing ``linalg.py`` alone would leave stale code in the
    solver's cache. The fingerprint of all kernel sources is kept next to the cache
    (``__pycache__`` of the package, or ``cache_dir``); when it changes, the cache files
    (``*.nbi``, ``*.nbc``) go and numba recompiles once.
    """
    stamp_dir = package_dir / '__pycache__' if cache_dir is None else cache_dir
    stamp = stamp_dir / FINGERPRINT_FILE
    current = fingerprint(package_dir)
    try:
        if stamp.read_text(encoding='ascii').strip() == current:
            return False
    except OSError:
        pass
    removed = False
    for pattern in ('*.nbi', '*.nbc'):
        for path in (package_dir if cache_dir is None else cache_dir).rglob(pattern):
            if cache_dir is None and path.parent.name != '__pycache__':
                continue
            try:
                path.unlink()
                removed = True
            except OSError:
                pass
    try:
        stamp_dir.mkdir(parents=True, exist_ok=True)
        stamp.write_text(current, encoding='ascii')
    except OSError:
        pass
    return removed


def configure_cache() -> Path | None:
    """Set ``NUMBA_CACHE_DIR`` when needed (before any kernel is decorated); returns it.

    Stale code is dropped (:func:`drop_stale_cache`) from the in-tree cache and from a
    directory chosen here, not from a ``NUMBA_CACHE_DIR`` given by the user.
    """
    given = bool(os.environ.get('NUMBA_CACHE_DIR'))
    chosen = choose_cache_dir()
    if not given:
        drop_stale_cache(PACKAGE_DIR, chosen)
    if chosen is not None and os.environ.get('NUMBA_CACHE_DIR') != str(chosen):
        os.environ['NUMBA_CACHE_DIR'] = str(chosen)
        from numba.core import config

        config.reload_config()
    return chosen


def lock_cache_files() -> bool:
    """Make numba's cache index and data files consistent across processes; True if done.

    Numba saves a new entry as: read the index, pick the first free data file number,
    write the index, write the data file. Two processes saving different signatures of
    one kernel at once (two test workers, or a planner and a simulator on a cold cache)
    can pick the same number, and the index can then name the other signature's machine
    code, which a later load would run. Here every save holds an exclusive ``flock`` on
    ``<index>.lock`` from reading the index to writing the data, and every load a shared
    one, so an index and its data files are only seen together. Without ``fcntl`` (not a
    POSIX system) numba's own behaviour stays.
    """
    try:
        import fcntl

        from numba.core.caching import IndexDataCacheFile
    except ImportError:
        return False
    if getattr(IndexDataCacheFile, '_i2c_ros_locked', False):
        return True
    save, load = IndexDataCacheFile.save, IndexDataCacheFile.load

    def locked(method: Callable[..., Any], mode: int) -> Callable[..., Any]:
        @functools.wraps(method)
        def call(self: Any, *args: Any) -> Any:
            try:
                handle = open(self._index_path + '.lock', 'a+b')
            except OSError:
                return method(self, *args)
            with handle:
                fcntl.flock(handle, mode)
                return method(self, *args)
        return call

    IndexDataCacheFile.save = locked(save, fcntl.LOCK_EX)  # type: ignore[method-assign]
    IndexDataCacheFile.load = locked(load, fcntl.LOCK_SH)  # type: ignore[method-assign]
    IndexDataCacheFile._i2c_ros_locked = True  # type: ignore[attr-defined]
    return True


def cache_files_locked() -> bool:
    """Whether numba's cache files are locked in this process (:func:`lock_cache_files`)."""
    try:
        from numba.core.caching import IndexDataCacheFile
    except ImportError:
        return False
    return bool(getattr(IndexDataCacheFile, '_i2c_ros_locked', False))


_SETUP_LOCK = threading.Lock()
_set_up: tuple[Path | None] | None = None
"""``(cache directory,)`` once :func:`setup` has run in this process, else ``None``."""


def setup() -> Path | None:
    """Set numba up for the package's kernels, once per process; returns the cache directory.

    :func:`configure_cache` (``NUMBA_CACHE_DIR`` when the in-tree cache is not writable,
    stale code dropped), :func:`lock_cache_files` and the warnings filter for
    :func:`entry`'s first-class function types. Idempotent: later calls return the first
    call's directory and change nothing. ``None``: numba's in-tree cache
    (``__pycache__`` next to the sources).
    """
    global _set_up
    with _SETUP_LOCK:
        if _set_up is None:
            chosen = configure_cache()
            lock_cache_files()
            warnings.filterwarnings('ignore',
                                    message='First-class function type feature is experimental')
            _set_up = (chosen,)
        return _set_up[0]


F = TypeVar('F', bound=Callable[..., Any])


def _njit(**options: Any) -> Callable[[Callable[..., Any]], Any]:
    """``numba.njit`` with the package's options (and ``options``), after :func:`setup`."""
    setup()
    from numba import njit

    return njit(**{'cache': True, 'nogil': True, 'error_model': 'numpy', **options})


def kernel(fn: F) -> F:
    """Compile ``fn`` in nopython mode, GIL released, machine code cached on disk.

    ``error_model='numpy'``: a float division by zero gives ``inf``/``nan`` (caught by the
    solver's finiteness checks) instead of a branch to raise ``ZeroDivisionError``.
    """
    return cast(F, _njit()(fn))


def _nrt_option_available() -> bool:
    try:
        from numba.core.cpu import CPUTargetOptions
    except ImportError:
        return False
    return hasattr(CPUTargetOptions, '_nrt')


def leaf(fn: F) -> F:
    """:func:`kernel` for code that allocates nothing: compiled without reference counting.

    The per-step kernels take many arrays (and views of work buffers); with numba's
    runtime every call pays atomic reference-count updates on each of them, which is
    most of the cost of a small kernel. Without the runtime (numba's ``_nrt=False``,
    used when this numba offers it) such a kernel cannot allocate arrays, which the
    compiler enforces; callers own every buffer.
    """
    options = {'_nrt': False} if _nrt_option_available() else {}
    return cast(F, _njit(**options)(fn))


def inline(fn: F) -> F:
    """A helper inlined into its callers at numba's IR level (``inline='always'``).

    For the few lines that make an array view (such as a C-contiguous matrix over a work
    buffer): a kernel without reference counting (:func:`leaf`) may not return a view it
    made, but inlined code has no function boundary to return across.
    """
    return cast(F, _njit(inline='always')(fn))


class Entry:
    """A cached kernel whose leading arguments are functions of fixed first-class types.

    Called with numba dispatchers in those positions, numba would otherwise compile (and
    fail to cache) one specialisation per function. Here each new combination of the other
    arguments' types is compiled once with an explicit signature whose function arguments
    have the given ``numba.types.FunctionType``; numba's cache then keys the machine code
    on that signature alone, so it serves every model and survives between processes,
    and the functions are called through pointers. Compilation is otherwise disabled, so
    a call either matches a compiled signature or compiles one here, under a lock
    (numba's ``disable_compile`` refuses a dispatcher without signatures, so its flag is
    set directly).
    """

    def __init__(self, fn: Callable[..., Any], function_types: tuple[Any, ...]) -> None:
        self.dispatcher = _njit()(fn)
        self.dispatcher._can_compile = False
        self.function_types = function_types
        self._lock = threading.Lock()
        functools.update_wrapper(self, fn)

    def __call__(self, *args: Any) -> Any:
        """Run the compiled kernel, compiling the signature of ``args`` on first sight."""
        try:
            return self.dispatcher(*args)
        except TypeError as error:
            if 'No matching definition' not in str(error):
                raise
        self.compile_for(args)
        return self.dispatcher(*args)

    def compile_for(self, args: tuple[Any, ...]) -> None:
        """Compile (or load from the cache) the signature of ``args``."""
        from numba import typeof

        count = len(self.function_types)
        signature = self.function_types + tuple(typeof(a) for a in args[count:])
        with self._lock:
            self.dispatcher._can_compile = True
            try:
                self.dispatcher.compile(signature)
            finally:
                self.dispatcher._can_compile = False


def entry(*function_types: Any) -> Callable[[Callable[..., Any]], Entry]:
    """Decorate a kernel whose first arguments are functions of ``function_types``."""
    def wrap(fn: Callable[..., Any]) -> Entry:
        return Entry(fn, tuple(function_types))

    return wrap


def cache_location() -> str:
    """Where the compiled kernels are cached (for diagnostics and the benchmark report).

    Runs :func:`setup` (a no-op once it has run), which decides it.
    """
    chosen = setup()
    return str(chosen) if chosen is not None else str(PACKAGE_DIR / '**' / '__pycache__')
