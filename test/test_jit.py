"""The numba cache directory: in-tree when writable, else a user or temporary directory."""
import os
import stat
import subprocess
import sys

import pytest

from i2c_ros import jit


def _read_only(path):
    path.mkdir(parents=True, exist_ok=True)
    path.chmod(stat.S_IRUSR | stat.S_IXUSR)


needs_permissions = pytest.mark.skipif(
    hasattr(os, 'geteuid') and os.geteuid() == 0,
    reason='root writes to read-only directories')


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
    assert jit.choose_cache_dir(pkg) == tmp_path / 'xdg' / 'i2c_ros' / 'numba'


def test_without_any_writable_home_the_cache_goes_to_tmp(monkeypatch, tmp_path):
    pkg = tmp_path / 'pkg'
    _unwritable(monkeypatch, tmp_path, lambda p: False)
    chosen = jit.choose_cache_dir(pkg)
    assert chosen.name.startswith('i2c_ros-numba-')


@needs_permissions
def test_read_only_directories_are_detected(tmp_path):
    ro = tmp_path / 'ro'
    _read_only(ro)
    try:
        assert not jit._writable(ro / '__pycache__')
        assert jit._writable(tmp_path / 'rw')
    finally:
        ro.chmod(stat.S_IRWXU)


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
    code = ('import pathlib, i2c_ros.jit as j; '
            'print(j.choose_cache_dir(pathlib.Path("/proc/i2c_ros_pkg")))')
    env = {k: v for k, v in os.environ.items() if k != 'NUMBA_CACHE_DIR'}
    env['XDG_CACHE_HOME'] = str(tmp_path / 'xdg')
    out = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == str(tmp_path / 'xdg' / 'i2c_ros' / 'numba')
