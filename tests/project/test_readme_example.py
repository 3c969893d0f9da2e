"""The README's library example runs and prints what the README says it prints.

The ``python`` block of the README section "Using it as a library" is executed as written; its
output must match the ``text`` block that follows it line by line, in order (a line ``...`` stands
for any number of lines, ``...`` inside a line for any text). The run's numbers are then checked
from the time series itself, not from the summary the example prints.
"""
from __future__ import annotations

import contextlib
import io
import re

import numpy as np

from tests.support.paths import REPO_ROOT

README = REPO_ROOT / 'README.md'


SECTION = '## Using it as a library'


def readme_example() -> tuple[str, list[str]]:
    """The section's python code and the lines of its expected-output block."""
    text = README.read_text(encoding='utf-8')
    assert SECTION in text, f'README has no section {SECTION!r}'
    section = text.split(SECTION, 1)[1].split('\n## ', 1)[0]
    code = re.search(r'```python\n(.*?)```', section, re.DOTALL)
    shown = re.search(r'```text\n(.*?)```', section, re.DOTALL)
    assert code and shown, 'the section needs a ```python block and a ```text block of its output'
    assert code.start() < shown.start(), 'the output block must follow the code'
    return code.group(1), shown.group(1).rstrip('\n').split('\n')


def matches_in_order(shown: list[str], printed: list[str]) -> str | None:
    """None if ``printed`` matches ``shown`` (with ``...`` wildcards), else the first unmatched line."""
    i, skip = 0, False
    for line in shown:
        if line.strip() == '...':
            skip = True
            continue
        pattern = re.compile('.*'.join(re.escape(part) for part in line.split('...')) + r'\Z')
        while i < len(printed) and not pattern.match(printed[i]):
            if not skip:
                return line
            i += 1
        if i == len(printed):
            return line
        i, skip = i + 1, False
    return None if skip or i == len(printed) else f'(extra printed line) {printed[i]}'


def test_matcher_refuses_a_wrong_or_missing_line() -> None:
    printed = ['a', 'b 12 µs', 'c']
    assert matches_in_order(['a', 'b ... µs', 'c'], printed) is None
    assert matches_in_order(['a', '...', 'c'], printed) is None
    assert matches_in_order(['a', 'c'], printed) == 'c'
    assert matches_in_order(['a', '...', 'd'], printed) == 'd'
    assert matches_in_order(['a', 'b ... µs'], printed) == '(extra printed line) c'


def test_readme_library_example_prints_what_the_readme_shows() -> None:
    code, shown = readme_example()
    namespace: dict[str, object] = {}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, f'{README}:{SECTION}', 'exec'), namespace)  # noqa: S102 - the README's own example
    printed = out.getvalue().rstrip('\n').split('\n')
    unmatched = matches_in_order(shown, printed)
    assert unmatched is None, f'README output line not printed: {unmatched!r}\nprinted:\n' + '\n'.join(printed)

    # The numbers behind the printed summary, straight from the series: the bite force holds the
    # 124 N target after the 0.2 s ramp and the incisor stays on its target.
    series, task = namespace['series'], namespace['task']
    hold = series['t_s'] >= task.force_ramp_s
    k = series.constraint_names.index('RBITE')
    bite_N = series['constraint_force_N'][hold, k]
    assert np.abs(bite_N - 124.0).max() < 0.01
    assert np.abs(series['incisor_m'] - series['target_incisor_m']).max() < 1e-8
    assert series.n == 500 and np.all((series['activation'] >= 0) & (series['activation'] <= 1))
