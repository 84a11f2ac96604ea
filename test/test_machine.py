"""``i2c_ros.machine``: the description that goes beside every measured figure."""
import datetime
import subprocess
from pathlib import Path

from i2c_ros import __version__, machine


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
