"""The repository is self-contained: no file cites a path or a tracker outside it.

A user's clone has neither the design pages the method came from nor the issue tracker:
the method is ``docs/method.md`` ("method section N"), and the reasons live in the docs.
"""
from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SKIP_DIRS = {'.git', '.venv', 'build', 'install', 'log', '__pycache__', '.pytest_cache',
             '.mypy_cache', '.ruff_cache', 'bags', 'table1-results', 'table1-quick'}
TEXT = {'.py', '.md', '.txt', '.yaml', '.yml', '.cfg', '.ini', '.toml', '.xml', '.sh', ''}
OUTSIDE = re.compile(r'\.\./shared|shared/design|method page|\bissue\b|\bissues #?\d'
                     r"|the issue's|/work/|/home/\w", re.IGNORECASE)


def _files() -> list[Path]:
    out = []
    for path in ROOT.rglob('*'):
        if any(part in SKIP_DIRS or part.startswith('.venv') or part.endswith('.egg-info')
               for part in path.parts):
            continue
        if path.is_file() and path.suffix in TEXT and path.stat().st_size < 2_000_000:
            out.append(path)
    return out


def test_no_file_cites_a_path_or_an_issue_outside_the_repository():
    found = []
    for path in _files():
        try:
            text = path.read_text(encoding='utf-8')
        except UnicodeDecodeError:
            continue
        for n, line in enumerate(text.splitlines(), 1):
            if OUTSIDE.search(line) and path.name != Path(__file__).name:
                found.append(f'{path.relative_to(ROOT)}:{n}: {line.strip()}')
    assert not found, '\n'.join(found)


def test_method_sections_cited_exist():
    sections = {int(m) for m in re.findall(r'^## (\d+)\.', (ROOT / 'docs' / 'method.md')
                                           .read_text(encoding='utf-8'), re.M)}
    cited = set()
    for path in _files():
        text = path.read_text(encoding='utf-8', errors='replace')
        for m in re.finditer(r'method sections? ((?:\d+(?:-\d+)?(?:, | and |, and )?)+)', text,
                             re.IGNORECASE):
            for part in re.findall(r'\d+(?:-\d+)?', m.group(1)):
                lo, _, hi = part.partition('-')
                cited.update(range(int(lo), int(hi or lo) + 1))
    assert cited and cited <= sections, sorted(cited - sections)
