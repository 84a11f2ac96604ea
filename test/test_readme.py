"""The README is a short guide; the generated reference pages agree with the code; links resolve.

docs/cli.md and docs/nodes.md hold tables generated from the argument parsers and the nodes'
declarations (``make readme``, :mod:`i2c_ros.commands.readme`); the README and the pages
of docs/ link to each other by relative paths and heading anchors.
"""
from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from i2c_ros import cli
from i2c_ros.commands import dispatch, readme
from i2c_ros.wire import names

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / 'README.md'
MAX_LINES = 250
FIRST = 40
LINK = re.compile(r'!?\[[^\]]*\]\(([^)\s]+)\)')


def test_generated_pages_are_up_to_date():
    changed = {str(p.relative_to(ROOT)): s for p, (_, s) in readme.stale(ROOT).items() if s}
    assert changed == {}, f'out of date: {changed}: run `make readme`'


def test_the_check_finds_a_parameter_an_option_or_a_topic_a_page_lacks(tmp_path, capsys):
    (tmp_path / 'docs').mkdir()
    for page in readme.PAGES:
        shutil.copy(ROOT / page, tmp_path / page)
    for page, line in (('docs/nodes.md', '| `replan_rate` |'),
                       ('docs/nodes.md', '| `policy` | publisher'),
                       ('docs/cli.md', '| `--duration DURATION` |')):
        path = tmp_path / page
        text = path.read_text(encoding='utf-8')
        assert line in text
        path.write_text('\n'.join(ln for ln in text.splitlines() if not ln.startswith(line)),
                        encoding='utf-8')
        assert cli.main(['readme', '--check', '--root', str(tmp_path)]) == 1
        assert 'out of date' in capsys.readouterr().out
        assert cli.main(['readme', '--root', str(tmp_path)]) == 0
        assert cli.main(['readme', '--check', '--root', str(tmp_path)]) == 0
        assert line in path.read_text(encoding='utf-8')


def test_a_page_without_its_section_is_one_line_and_exit_code_2(tmp_path, capsys):
    (tmp_path / 'docs').mkdir()
    for page in readme.PAGES:
        shutil.copy(ROOT / page, tmp_path / page)
    (tmp_path / 'docs' / 'cli.md').write_text('# no section\n', encoding='utf-8')
    assert cli.main(['readme', '--check', '--root', str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and 'generated: commands' in err


def test_every_command_node_parameter_and_topic_is_in_the_reference():
    from i2c_ros.ros.parameter_help import ENTRIES, TOPICS

    commands = (ROOT / 'docs' / 'cli.md').read_text(encoding='utf-8')
    for name in dispatch.COMMANDS:
        assert f'## `i2c-ros {name}`' in commands
    nodes = (ROOT / 'docs' / 'nodes.md').read_text(encoding='utf-8')
    for node in (names.PLANNER_NODE, names.SIMULATOR_NODE, names.EXECUTOR_NODE):
        for e in ENTRIES[node]():
            assert f'| `{e.name}` |' in nodes
        for t in TOPICS[node]:
            assert f'| `{t.name}` | {t.entity}' in nodes


def test_the_planners_lifecycle_table_has_every_transition_it_implements():
    from i2c_ros.ros.planner_node import PlannerNode

    nodes = (ROOT / 'docs' / 'nodes.md').read_text(encoding='utf-8')
    table = nodes[nodes.index('| state / transition |'):]
    table = table[:table.index('\n\n')]
    rows = {row.split('|')[1].strip() for row in table.splitlines()[2:]}
    implemented = {name[len('on_'):] for name in vars(PlannerNode)
                   if name.startswith('on_') and name != 'on_error'}
    assert implemented <= {r.split(' ')[0] for r in rows}, implemented
    assert {'*unconfigured*', '*inactive*', '*active*'} <= rows


def test_the_readme_is_a_guide_with_the_two_commands_up_front():
    lines = README.read_text(encoding='utf-8').splitlines()
    assert len(lines) <= MAX_LINES, f'README has {len(lines)} lines, at most {MAX_LINES}'
    first = '\n'.join(lines[:FIRST])
    makefile = (ROOT / 'Makefile').read_text(encoding='utf-8')
    for target in ('demo', 'test'):
        assert re.search(rf'^{target}:', makefile, re.M), target
        assert re.search(rf'^ {{4}}make {target}\b', first, re.M), f'make {target}'
    assert 'prints' in first and 'summary' in first  # what the user sees
    pictures = [m.group(1) for m in LINK.finditer(first) if m.group(0).startswith('!')]
    assert pictures and all((ROOT / p).is_file() and p.endswith('.png') for p in pictures)
    assert '<!-- generated:' not in '\n'.join(lines)


def _slug(heading: str) -> str:
    """The anchor GitHub gives a Markdown heading."""
    text = re.sub(r'[^\w\- ]', '', heading.strip().lower().replace('`', ''))
    return text.replace(' ', '-')


def _anchors(path: Path) -> set[str]:
    text = path.read_text(encoding='utf-8')
    text = re.sub(r'```.*?```', '', text, flags=re.S)
    return {_slug(m.group(1)) for m in re.finditer(r'^#+ (.+)$', text, re.M)}


def _broken_links(page: Path) -> list[str]:
    broken = []
    text = page.read_text(encoding='utf-8')
    for target in (m.group(1) for m in LINK.finditer(text)):
        if re.match(r'[a-z]+:', target):
            continue
        file_part, _, anchor = target.partition('#')
        path = (page.parent / file_part).resolve() if file_part else page
        if not path.exists():
            broken.append(target)
        elif anchor and path.suffix == '.md' and anchor not in _anchors(path):
            broken.append(target)
    return broken


PAGES = [README, *sorted((ROOT / 'docs').glob('*.md')), ROOT / 'docs' / 'results' / 'README.md']


@pytest.mark.parametrize('page', PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_links_resolve_to_files_and_headings(page):
    assert _broken_links(page) == []


def test_the_link_check_finds_a_missing_file_and_a_missing_heading(tmp_path):
    page = tmp_path / 'page.md'
    (tmp_path / 'other.md').write_text('# A heading\n', encoding='utf-8')
    page.write_text('[a](other.md#a-heading) [b](gone.md) [c](other.md#none) [d](#self)\n'
                    '## Self\n', encoding='utf-8')
    assert _broken_links(page) == ['gone.md', 'other.md#none']
