"""``i2c-ros readme``: regenerate the README's tables of parameters and options (hidden).

The README holds three generated sections, each between ``<!-- generated: NAME -->`` and
``<!-- end generated: NAME -->``:

- ``planner_node parameters`` and ``simulator_node parameters``: every parameter of each
  node, from the nodes' one declaration (:mod:`i2c_ros.ros.parameter_help`, the same text
  ``<node> --help`` prints);
- ``commands``: every ``i2c-ros`` command with its options, from the argument parsers of
  :mod:`i2c_ros.commands.dispatch` (the same text ``i2c-ros <command> --help`` prints).

``i2c-ros readme`` rewrites them in place (after a parameter or an option is added, say);
``--check`` only reports the sections that differ, with exit code 1
(``test/test_readme.py`` does the same).
"""
from __future__ import annotations

import argparse
import re
from collections.abc import Callable
from pathlib import Path

from i2c_ros.commands import CommandError
from i2c_ros.wire import names

HELP = 'regenerate the README tables of node parameters and command options'
README = Path(__file__).resolve().parents[2] / 'README.md'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``readme``."""
    parser.add_argument('--readme', default=str(README), metavar='PATH',
                        help='the README to update (default: the repository\'s)')
    parser.add_argument('--check', action='store_true',
                        help='change nothing; exit 1 if a generated section is out of date')


def _node_table(node: str) -> Callable[[], str]:
    def table() -> str:
        from i2c_ros.ros.parameter_help import ENTRIES, markdown_table, standard_parameters

        return (f'`{node} --help` prints the same.\n\n' + markdown_table(ENTRIES[node]())
                + '\n\nAlso ' + standard_parameters(node).replace('<', '`<', 1)
                .replace(' (read-only), with', '` (read-only), with', 1))
    return table


def _option_text(action: argparse.Action) -> str:
    if not action.option_strings:
        return str(action.metavar or action.dest)
    if action.nargs == 0:
        return ', '.join(action.option_strings)
    metavar = action.metavar or (
        '{' + ','.join(map(str, action.choices)) + '}' if action.choices
        else action.dest.upper())
    text = f' {metavar}' + (' ...' if action.nargs in ('+', '*') else '')
    return ', '.join(o + text for o in action.option_strings)


def _default_text(action: argparse.Action) -> str:
    value = action.default
    if value in (None, False, argparse.SUPPRESS) or value == [] or action.nargs == 0:
        return ''
    if isinstance(value, (list, tuple)):
        return ' '.join(map(str, value))
    return str(value)


def commands_section() -> str:
    """Every visible command of ``i2c-ros`` with a table of its options."""
    from i2c_ros.commands.dispatch import COMMANDS, build_parser

    parser = build_parser()
    subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    parts = ['`i2c-ros COMMAND --help` prints the same.']
    for name in COMMANDS:
        sub = subs.choices[name]
        formatter = sub._get_formatter()
        rows = ['| option | meaning |', '|---|---|']
        for action in sub._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            meaning = formatter._expand_help(action) if action.help else ''
            default = '' if 'default' in meaning else _default_text(action)
            meaning += f' (default: {default})' if default else ''
            rows.append(f'| `{_option_text(action)}` | {_cell(meaning)} |')
        parts += [f'#### `i2c-ros {name}`', f'{sub.description[:1].upper()}'
                  f'{sub.description[1:]}.', '\n'.join(rows)]
    return '\n\n'.join(parts)


def _cell(text: str) -> str:
    return text.replace('|', '\\|').replace('\n', ' ')


SECTIONS: dict[str, Callable[[], str]] = {
    f'{names.PLANNER_NODE} parameters': _node_table(names.PLANNER_NODE),
    f'{names.SIMULATOR_NODE} parameters': _node_table(names.SIMULATOR_NODE),
    'commands': commands_section,
}


def regenerate(text: str) -> tuple[str, list[str]]:
    """``text`` with every generated section rewritten; and the names of those that changed.

    Raises :class:`CommandError` for a section whose markers are missing.
    """
    changed = []
    for name, make in SECTIONS.items():
        pattern = re.compile(rf'<!-- generated: {re.escape(name)} -->(.*?)'
                             rf'<!-- end generated: {re.escape(name)} -->', re.S)
        match = pattern.search(text)
        if match is None:
            raise CommandError(f'the README has no "<!-- generated: {name} -->" section')
        body = f'\n{make()}\n'
        if match.group(1) != body:
            changed.append(name)
            text = text[:match.start(1)] + body + text[match.end(1):]
    return text, changed


def run(args: argparse.Namespace) -> int:
    """Rewrite (or with ``--check`` only compare) the README's generated sections."""
    path = Path(args.readme)
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as err:
        raise CommandError(f'cannot read {path}: {err.strerror or err}') from None
    new, changed = regenerate(text)
    if args.check:
        if changed:
            print(f'{path}: out of date: {", ".join(changed)} (run: i2c-ros readme)')
            return 1
        print(f'{path}: up to date')
        return 0
    if changed:
        path.write_text(new, encoding='utf-8')
    print(f'{path}: ' + (f'rewrote {", ".join(changed)}' if changed else 'up to date'))
    return 0
