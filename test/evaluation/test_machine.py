"""``i2c_ros.evaluation.machine``: the description that goes beside every measured figure."""
import datetime
import os
import shutil
import subprocess
import sys
from pathlib import Path

from i2c_ros import __version__
from i2c_ros.evaluation import machine


def test_describe_names_the_machine_the_date_and_the_commit():
    info = machine.describe()
    assert info['cores'] >= 1 and info['cpu'] and info['python'].count('.') == 2
    when = datetime.datetime.strptime(str(info['date_utc']), '%Y-%m-%dT%H:%M:%SZ')
    now = datetime.datetime.now(datetime.timezone.utc).replace(tzinfo=None)
    assert abs((now - when).total_seconds()) < 60
    assert info['i2c_ros'] == __version__
    head = subprocess.run(['git', 'rev-parse', 'HEAD'], cwd=Path(machine.__file__).parent,
                          capture_output=True, text=True, check=False)
    expected = head.stdout.strip() if head.returncode == 0 else None
    assert info['commit'] == expected


def test_load_average_and_its_text_agree():
    load = machine.load_average()
    assert len(load) in (0, 3) and all(v >= 0.0 for v in load)
    text = machine.load_text()
    assert text == 'unknown' if not load else len(text.split(', ')) == 3


def test_an_installed_copy_inside_another_repository_has_no_commit(tmp_path):
    """A copy of the package in a directory of some other git work tree (a venv there)."""
    subprocess.run(['git', 'init', '-q', str(tmp_path)], check=True)
    subprocess.run(['git', '-C', str(tmp_path), '-c', 'user.name=t', '-c', 'user.email=t@t',
                    'commit', '-q', '--allow-empty', '-m', 'other'], check=True)
    copy = tmp_path / 'venv' / 'site-packages' / 'i2c_ros'
    copy.mkdir(parents=True)
    (copy / '__init__.py').write_text(f'__version__ = {__version__!r}\n')
    (copy / 'evaluation').mkdir()
    (copy / 'evaluation' / '__init__.py').write_text('')
    shutil.copy(machine.__file__, copy / 'evaluation' / 'machine.py')
    out = subprocess.run([sys.executable, '-c', 'from i2c_ros.evaluation import machine; '
                          'print(machine.commit())'], cwd=copy.parent, capture_output=True,
                         text=True, env={**os.environ, 'PYTHONPATH': str(copy.parent)},
                         check=True)
    assert out.stdout.strip() == 'None'

