"""The README and docs/ point at things that exist.

* every relative link of README.md and docs/*.md resolves to a file, and its ``#anchor`` to a heading
  of that file (GitHub's heading slugs);
* the README links every page of docs/;
* every ``jaw-lab <sub-command>`` and ``./run.sh <command>`` in a code span or shell block of the
  README and docs/ exists in the CLI parser, with the options written after it;
* every file path (or glob) and dotted module path in a code span of the README and docs/ exists (a dotted
  path may end in a name defined at the top level of its module).
"""
from __future__ import annotations

import argparse
import ast
import re
from functools import cache
from pathlib import Path

import pytest

from jaw_tasks.app.cli import build_parser
from tests.support.paths import REPO_ROOT as ROOT

PAGES = [ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md'))]


PACKAGES = ('jaw_sim', 'jaw_inverse', 'jaw_tasks')


#: A file path (or glob) under a package or a project folder; a dotted path of a package's module.
FILE_PATH = re.compile(r'(?<![\w./])((?:%s|bench|tests|config)/[\w./*]*[\w*])' % '|'.join(PACKAGES))  # noqa: UP031


DOTTED_PATH = re.compile(r'(?<![\w./])((?:%s)(?:\.\w+)+)' % '|'.join(PACKAGES))  # noqa: UP031


RUN_SH_COMMANDS = {'test', 'bench'}  # run.sh's own; anything else goes to jaw-lab


def slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r'[`*]', '', heading.strip().lower())
    return re.sub(r'[^\w\- ]', '', text).replace(' ', '-')


def headings(path: Path) -> set[str]:
    text = re.sub(r'```.*?```', '', path.read_text(encoding='utf-8'), flags=re.DOTALL)
    return {slug(m.group(1)) for m in re.finditer(r'^#+ +(.+)$', text, re.MULTILINE)}


def links(path: Path) -> list[str]:
    text = re.sub(r'```.*?```', '', path.read_text(encoding='utf-8'), flags=re.DOTALL)
    return [m.group(1) for m in re.finditer(r'\]\(([^)\s]+)\)', text) if not re.match(r'\w+:', m.group(1))]


def code_snippets(path: Path) -> list[str]:
    """Inline code spans, and each line of the shell blocks (```bash / ```sh)."""
    text = path.read_text(encoding='utf-8')
    snippets = [line for block in re.findall(r'```(?:bash|sh)\n(.*?)```', text, re.DOTALL)
                for line in block.split('\n')]
    prose = re.sub(r'```.*?```', '', text, flags=re.DOTALL)
    return snippets + [span.replace('\n', ' ') for span in re.findall(r'`([^`]+)`', prose)]


@cache
def subcommands() -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def cli_mentions() -> list[tuple[str, str, list[str]]]:
    """(page, command, options written after it) for every jaw-lab / run.sh command in code."""
    found = []
    for page in PAGES:
        for snippet in code_snippets(page):
            # jaw-lab's own option (--debug) may come first; a command's options end at && ; | or #
            for m in re.finditer(r'(?:jaw-lab|\./run\.sh)(?: +--debug)? +([a-z][a-z_-]*)([^#&;|]*)', snippet):
                found.append((page.name, m.group(1), re.findall(r'(?<![\w-])--[\w-]+', m.group(2))))
    return found


@cache
def top_level_names(module_file: Path) -> frozenset[str]:
    """Names a module defines at its top level, or re-exports in its ``__all__``."""
    tree = ast.parse(module_file.read_text(encoding='utf-8'))
    names = set()
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == '__all__' for t in node.targets):
            names.update(ast.literal_eval(node.value))
        if isinstance(node, (ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names.update(t.id for t in targets if isinstance(t, ast.Name))
    return frozenset(names)


def dotted_path_problem(dotted: str) -> str | None:
    """None if ``a.b.c[.name[.attr]]`` is a module (or a name in one), else what is missing."""
    parts = dotted.split('.')
    for n in range(len(parts), 0, -1):
        base = ROOT.joinpath(*parts[:n])
        module = base.with_suffix('.py') if base.with_suffix('.py').exists() else base / '__init__.py'
        if module.exists():
            rest = parts[n:]
            if rest and rest[0] not in top_level_names(module):
                return f'{rest[0]} is not defined at the top level of {module.relative_to(ROOT)}'
            return None
    return 'no such module'


def code_paths() -> list[tuple[str, str]]:
    found = []
    for page in PAGES:
        for snippet in code_snippets(page):
            found += [(page.name, m.group(1)) for m in FILE_PATH.finditer(snippet)]
            found += [(page.name, m.group(1)) for m in DOTTED_PATH.finditer(snippet)]
    return found


@pytest.mark.parametrize('page', PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_relative_links_resolve(page: Path) -> None:
    for link in links(page):
        target, _, anchor = link.partition('#')
        path = (page.parent / target).resolve() if target else page
        assert path.exists(), f'{page.name}: link {link!r} points at a missing file'
        if anchor and path.suffix == '.md':
            assert anchor in headings(path), f'{page.name}: link {link!r}: no heading #{anchor} in {path.name}'


def test_readme_links_every_docs_page() -> None:
    linked = {(ROOT / link.partition('#')[0]).resolve() for link in links(ROOT / 'README.md')}
    missing = [p.name for p in PAGES[1:] if p.resolve() not in linked]
    assert not missing, f'README.md does not link docs/{missing}'


def test_slug_follows_github() -> None:
    assert slug('2026-12-13: real-time stepping') == '2026-12-13-real-time-stepping'
    assert slug('The ROS 2 graph (`jaw_tasks.ros`)') == 'the-ros-2-graph-jaw_tasksros'


def test_the_pages_mention_cli_commands() -> None:
    """Guards the extraction below: the README shows at least the four sub-commands."""
    assert {c for page, c, _ in cli_mentions() if page == 'README.md'} >= set(subcommands())


def test_every_cli_command_and_option_mentioned_exists() -> None:
    problems = []
    for page, command, options in cli_mentions():
        if command in RUN_SH_COMMANDS:
            continue
        parser = subcommands().get(command)
        if parser is None:
            problems.append(f'{page}: `{command}` is not a jaw-lab sub-command ({sorted(subcommands())})')
            continue
        known = {s for a in parser._actions for s in a.option_strings}
        problems += [f'{page}: jaw-lab {command} has no option {o}' for o in options if o not in known]
    assert not problems, '\n'.join(problems)


def test_every_path_and_module_mentioned_exists() -> None:
    mentions = code_paths()
    assert len(mentions) > 50, 'the extraction found almost nothing: is the pattern still right?'
    problems = []
    for page, path in mentions:
        if '/' in path:
            if not any(ROOT.glob(path)):
                problems.append(f'{page}: {path} does not exist')
        elif (problem := dotted_path_problem(path)) is not None:
            problems.append(f'{page}: {path}: {problem}')
    assert not problems, '\n'.join(problems)
