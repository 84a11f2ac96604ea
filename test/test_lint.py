"""Lint as the ament templates would: ruff with pycodestyle, pyflakes and pydocstyle rules."""
import pathlib
import shutil
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_ruff_is_clean():
    ruff = shutil.which('ruff') or str(pathlib.Path(sys.executable).parent / 'ruff')
    out = subprocess.run([ruff, 'check', 'i2c_ros', 'test', 'launch', 'setup.py'], cwd=ROOT,
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
