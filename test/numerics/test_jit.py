"""The numba set-up: nothing on import, once by ``setup()``; the cache directory: in-tree when
writable, else a user or temporary directory."""
import json
import os
import pathlib
import subprocess
import sys

from i2c_ros.numerics import jit

READ_ONLY_PACKAGE = r'''
import json, os, sys
import i2c_ros.numerics.jit as j

real = j._writable
j._writable = lambda p: p != j.PACKAGE_DIR / '__pycache__' and real(p)  # a read-only install
'''
"""The start of a fresh interpreter whose package directory counts as read-only, so that
``setup()`` has to choose a ``NUMBA_CACHE_DIR`` (under the test's ``XDG_CACHE_HOME``)."""


def _fresh(tmp_path, code):
    env = {k: v for k, v in os.environ.items() if k != 'NUMBA_CACHE_DIR'}
    env['XDG_CACHE_HOME'] = str(tmp_path / 'xdg')
    out = subprocess.run([sys.executable, '-c', READ_ONLY_PACKAGE + code], env=env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_importing_jit_sets_nothing_up_and_setup_does_it_once(tmp_path):
    state = _fresh(tmp_path, r'''
import warnings
imported = {'numba_loaded': 'numba' in sys.modules,
            'cache_dir': os.environ.get('NUMBA_CACHE_DIR'), 'locked': j.cache_files_locked()}
from numba.core import config
from numba.core.caching import IndexDataCacheFile
chosen = j.setup()
save, filters = IndexDataCacheFile.save, list(warnings.filters)
first = {'chosen': str(chosen), 'cache_dir': os.environ.get('NUMBA_CACHE_DIR'),
         'numba_cache_dir': config.CACHE_DIR, 'locked': j.cache_files_locked(),
         'wrapped_once': not hasattr(save.__wrapped__, '__wrapped__'),
         'silenced': any('First-class function' in str(f[1]) for f in filters)}
os.environ['NUMBA_CACHE_DIR'] = '/nowhere'
again = j.setup()
second = {'same': again == chosen, 'save_kept': IndexDataCacheFile.save is save,
          'filters_kept': list(warnings.filters) == filters, 'location': j.cache_location()}
print(json.dumps({'imported': imported, 'first': first, 'second': second}))
''')
    assert state['imported'] == {'numba_loaded': False, 'cache_dir': None, 'locked': False}
    first = state['first']
    assert first['chosen'].startswith(str(tmp_path / 'xdg' / 'i2c_ros' / 'numba') + '/')
    assert first['cache_dir'] == first['numba_cache_dir'] == first['chosen']
    assert first['locked'] and first['wrapped_once'] and first['silenced']
    assert state['second'] == {'same': True, 'save_kept': True, 'filters_kept': True,
                               'location': first['chosen']}
    assert (pathlib.Path(first['chosen']) / jit.FINGERPRINT_FILE).is_file()


def test_the_first_kernel_defined_sets_numba_up_and_caches_where_it_chose(tmp_path):
    """Library use without an entry point (``from i2c_ros import tasks``, a notebook)."""
    state = _fresh(tmp_path, r'''
before = j._set_up
import i2c_ros.tasks
step = sys.modules['i2c_ros.tasks.pendulum'].pendulum_step
print(json.dumps({'before': before, 'chosen': str(j.setup()), 'locked': j.cache_files_locked(),
                  'kernel_cache': step._cache._cache_path}))
''')
    assert state['before'] is None and state['locked']
    assert state['chosen'].startswith(str(tmp_path / 'xdg') + '/')
    assert state['kernel_cache'].startswith(state['chosen'] + '/')


def test_kernel_sources_are_found_in_the_installed_package():
    """The fingerprint covers the package's kernels (``PACKAGE_DIR`` is ``i2c_ros/``)."""
    found = {str(p.relative_to(jit.PACKAGE_DIR)) for p in jit.kernel_sources()}
    assert (jit.PACKAGE_DIR / 'cli.py').is_file()
    assert {'solver/estep.py', 'numerics/jit.py', 'numerics/linalg.py',
            'tasks/pendulum.py'} <= found
    users = {str(p.relative_to(jit.PACKAGE_DIR)) for p in jit.PACKAGE_DIR.rglob('*.py')
             if any(line.startswith('from i2c_ros.numerics.jit import')
                    for line in p.read_text().splitlines())}  # at the top, with kernels
    assert len(users) > 10 and users <= found


def test_an_explicit_numba_cache_dir_is_kept(monkeypatch, tmp_path):
    monkeypatch.setenv('NUMBA_CACHE_DIR', str(tmp_path / 'mine'))
    assert jit.choose_cache_dir(tmp_path / 'pkg') == tmp_path / 'mine'


def test_a_writable_package_keeps_the_in_tree_cache(monkeypatch, tmp_path):
    monkeypatch.delenv('NUMBA_CACHE_DIR', raising=False)
    assert jit.choose_cache_dir(tmp_path / 'pkg') is None


def _unwritable(monkeypatch, tmp_path, writable):
    monkeypatch.delenv('NUMBA_CACHE_DIR', raising=False)
    monkeypatch.setenv('XDG_CACHE_HOME', str(tmp_path / 'xdg'))
    real = jit._writable
    monkeypatch.setattr(jit, '_writable', lambda p: real(p) and writable(p))


def test_a_read_only_package_caches_in_the_user_cache_dir(monkeypatch, tmp_path):
    pkg = tmp_path / 'pkg'
    _unwritable(monkeypatch, tmp_path, lambda p: pkg not in p.parents)
    chosen = jit.choose_cache_dir(pkg)
    assert chosen.parent == tmp_path / 'xdg' / 'i2c_ros' / 'numba'
    assert jit.choose_cache_dir(tmp_path / 'other') != chosen


def test_without_any_writable_home_the_cache_goes_to_tmp(monkeypatch, tmp_path):
    pkg = tmp_path / 'pkg'
    _unwritable(monkeypatch, tmp_path, lambda p: False)
    chosen = jit.choose_cache_dir(pkg)
    assert chosen.parent.name.startswith('i2c_ros-numba-')


def test_read_only_directories_are_detected(tmp_path):
    # /proc is read-only even for root, unlike a chmod-ed directory
    assert not jit._writable(pathlib.Path('/proc/i2c_ros_pkg/__pycache__'))
    assert jit._writable(tmp_path / 'rw')


def test_configure_cache_reaches_numba_already_imported(monkeypatch, tmp_path):
    from numba.core import config

    monkeypatch.setenv('NUMBA_CACHE_DIR', '')
    monkeypatch.setattr(jit, 'choose_cache_dir', lambda: tmp_path / 'cache')
    try:
        assert jit.configure_cache() == tmp_path / 'cache'
        assert config.CACHE_DIR == str(tmp_path / 'cache')
    finally:
        monkeypatch.undo()
        config.reload_config()


def test_a_fresh_process_on_a_read_only_install_caches_elsewhere(tmp_path):
    code = ('import pathlib, i2c_ros.numerics.jit as j; '
            'print(j.choose_cache_dir(pathlib.Path("/proc/i2c_ros_pkg")))')
    env = {k: v for k, v in os.environ.items() if k != 'NUMBA_CACHE_DIR'}
    env['XDG_CACHE_HOME'] = str(tmp_path / 'xdg')
    out = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().startswith(str(tmp_path / 'xdg' / 'i2c_ros' / 'numba') + '/')


def _fake_package(root):
    (root / 'sub' / '__pycache__').mkdir(parents=True)
    (root / 'kern.py').write_text('from numba import njit\n')
    (root / 'plain.py').write_text('x = 1\n')
    (root / 'sub' / 'more.py').write_text('    import numba\n')
    cached = [root / 'sub' / '__pycache__' / 'kern.f-1.py311.nbi',
              root / 'sub' / '__pycache__' / 'kern.f-1.py311.1.nbc']
    for path in cached:
        path.write_bytes(b'x')
    return cached


def test_kernel_sources_are_the_modules_importing_numba(tmp_path):
    _fake_package(tmp_path)
    assert [p.name for p in jit.kernel_sources(tmp_path)] == ['kern.py']


def test_stale_in_tree_cache_is_dropped_when_a_kernel_source_changes(tmp_path):
    cached = _fake_package(tmp_path)
    keep = tmp_path / 'data.nbi'
    keep.write_bytes(b'not in a __pycache__')
    assert jit.drop_stale_cache(tmp_path)
    assert not any(p.exists() for p in cached) and keep.exists()
    for path in cached:
        path.write_bytes(b'x')
    (tmp_path / 'plain.py').write_text('x = 2\n')
    assert not jit.drop_stale_cache(tmp_path)
    assert all(p.exists() for p in cached)
    (tmp_path / 'kern.py').write_text('from numba import njit\n# edited\n')
    assert jit.drop_stale_cache(tmp_path)
    assert not any(p.exists() for p in cached)


def test_stale_cache_in_a_chosen_directory_is_dropped(tmp_path):
    pkg, cache = tmp_path / 'pkg', tmp_path / 'cache'
    pkg.mkdir()
    _fake_package(pkg)
    entry = cache / 'pkg_abc' / 'kern.f-1.py311.nbi'
    entry.parent.mkdir(parents=True)
    entry.write_bytes(b'x')
    assert jit.drop_stale_cache(pkg, cache)
    assert not entry.exists() and (cache / jit.FINGERPRINT_FILE).is_file()
    assert not jit.drop_stale_cache(pkg, cache)


def test_concurrent_cache_saves_keep_every_entry_with_its_own_data(tmp_path):
    """Eight threads saving 25 signatures each into one kernel's cache: every entry loads its
    own data (numba's unlocked save loses or mixes most of them here: the index is read and
    written around each save)."""
    import threading

    from numba.core.caching import IndexDataCacheFile

    jit.setup()
    assert jit.cache_files_locked() and IndexDataCacheFile._i2c_ros_locked
    cache = IndexDataCacheFile(str(tmp_path), 'kernel-1.py311', 'stamp')

    def save(worker):
        for i in range(25):
            cache.save((worker, i), ('data', worker, i))

    threads = [threading.Thread(target=save, args=(w,)) for w in range(8)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    loaded = {(w, i): cache.load((w, i)) for w in range(8) for i in range(25)}
    assert all(value == ('data', *key) for key, value in loaded.items())
    assert len(list(tmp_path.glob('kernel-1.py311.*.nbc'))) == 200
