"""The README's generated tables (node parameters, command options) agree with the code."""
from __future__ import annotations

from pathlib import Path

from i2c_ros import cli
from i2c_ros.commands import dispatch, readme

README = Path(__file__).resolve().parents[1] / 'README.md'


def test_readme_tables_are_generated_from_the_current_code():
    text = README.read_text(encoding='utf-8')
    _, changed = readme.regenerate(text)
    assert changed == [], f'README out of date in {changed}: run `i2c-ros readme`'


def test_the_check_finds_a_parameter_or_an_option_the_readme_lacks(tmp_path, capsys):
    text = README.read_text(encoding='utf-8')
    for line in ('| `replan_rate` |', '| `--duration DURATION` |'):
        assert line in text
        stale = tmp_path / 'README.md'
        stale.write_text('\n'.join(ln for ln in text.splitlines() if not ln.startswith(line)))
        assert cli.main(['readme', '--check', '--readme', str(stale)]) == 1
        assert 'out of date' in capsys.readouterr().out
        assert cli.main(['readme', '--readme', str(stale)]) == 0
        assert cli.main(['readme', '--check', '--readme', str(stale)]) == 0
        assert line in stale.read_text(encoding='utf-8')


def test_every_command_and_node_parameter_is_in_the_readme():
    from i2c_ros.ros.parameter_help import ENTRIES

    text = README.read_text(encoding='utf-8')
    for name in dispatch.COMMANDS:
        assert f'#### `i2c-ros {name}`' in text
    for entries in ENTRIES.values():
        for e in entries():
            assert f'| `{e.name}` |' in text
