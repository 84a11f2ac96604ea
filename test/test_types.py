"""mypy over ``i2c_ros`` with the repository's ``mypy.ini``.

Strict on the solver, the tasks, the policy, the receding-horizon planner and the options;
mypy's default checks on every other module of the package. mypy runs in a child process
of this interpreter, so it sees the same installed packages (numpy's and matplotlib's
type information, the libraries without it listed in ``mypy.ini``).
"""
import configparser
import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'mypy.ini'
STRICT = ('i2c_ros.tasks.*', 'i2c_ros.solver.*', 'i2c_ros.planner.*',
          'i2c_ros.wire.policy_message', 'i2c_ros.execution.*')
STRICT_FLAGS = ('disallow_any_generics', 'disallow_subclassing_any', 'disallow_untyped_calls',
                'disallow_untyped_defs', 'disallow_incomplete_defs', 'check_untyped_defs',
                'warn_return_any', 'strict_equality')


def _sections() -> dict[str, configparser.SectionProxy]:
    parser = configparser.ConfigParser()
    assert parser.read(CONFIG), f'{CONFIG} is missing'
    out = {}
    for name in parser.sections():
        if name.startswith('mypy-'):
            for pattern in name[len('mypy-'):].split(','):
                out[pattern.strip()] = parser[name]
    out['mypy'] = parser['mypy']
    return out


def test_config_is_strict_where_the_issue_asks():
    """Each strict module has every per-module flag of ``--strict`` on, and nothing in the
    package switches the default checks off."""
    sections = _sections()
    for module in STRICT:
        assert module in sections, f'{module}: no strict section in mypy.ini'
        for flag in STRICT_FLAGS:
            section = sections[module] if flag in sections[module] else sections['mypy']
            assert section.getboolean(flag, fallback=False), f'{module}: {flag} is not on'
        assert not sections[module].getboolean('implicit_reexport', fallback=True), module
    for pattern, section in sections.items():
        if pattern == 'i2c_ros' or pattern.startswith('i2c_ros.'):
            assert not section.getboolean('ignore_errors', fallback=False), pattern
            assert not section.getboolean('ignore_missing_imports', fallback=False), pattern
            assert section.get('follow_imports', 'normal') == 'normal', pattern
    assert sections['mypy'].get('files', '').strip() == 'i2c_ros'


def test_mypy_reports_no_errors():
    if importlib.util.find_spec('mypy') is None:
        pytest.fail('mypy is not installed here: pip install -r requirements/test.txt')
    out = subprocess.run([sys.executable, '-m', 'mypy', '--config-file', str(CONFIG)],
                         cwd=ROOT, capture_output=True, text=True, timeout=600)
    report = (out.stdout + out.stderr).strip()
    if out.returncode != 0:
        pytest.fail(f'mypy found errors:\n{report}', pytrace=False)
    sources = [p for p in (ROOT / 'i2c_ros').rglob('*.py') if '__pycache__' not in p.parts]
    match = re.search(r'no issues found in (\d+) source files', report)
    assert match and int(match.group(1)) == len(sources), report
