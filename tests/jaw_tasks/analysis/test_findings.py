"""jaw_tasks.analysis.findings: the same findings in HTML, Markdown and JSON; numbers without '-0.0'."""
from __future__ import annotations

import html
import json
import re

from jaw_tasks.analysis.findings import (
    PROBLEM,
    WARNING,
    Finding,
    FindingGroup,
    findings_html,
    findings_json,
    findings_markdown,
    number,
)

GROUPS = (FindingGroup('run <a>', (Finding('complete: 3 steps'), Finding('left its target at 0.2 s', WARNING,
                                                                          {'left_at_s': 0.2})), 'run-a'),
          FindingGroup('bags', (Finding('x.mcap: truncated', PROBLEM),)))


def test_numbers_never_show_a_negative_zero() -> None:
    assert [number(v, 1) for v in (-0.04, -0.0, 0.04, -0.06, 12.345)] == ['0.0', '0.0', '0.0', '-0.1', '12.3']
    assert number(-1e-12, 3) == '0.000' and number(float('nan'), 2) == '–' and number(float('-inf'), 2) == '–'


def test_each_finding_is_one_line_in_every_rendering() -> None:
    page = findings_html(GROUPS)
    lines = re.findall(r'<li class="(\w+)" data-finding="1">(.*?)</li>', page)
    assert [(level, html.unescape(text)) for level, text in lines] == [
        ('info', 'complete: 3 steps'), ('warning', '⚠ left its target at 0.2 s'), ('problem', '✖ x.mcap: truncated')]
    assert '<a href="#run-a">run &lt;a&gt;</a>' in page and 'data-group="run &lt;a&gt;"' in page
    assert page.index('id="findings"') < page.index('data-finding')
    text = findings_markdown(GROUPS)
    assert [line for line in text.splitlines() if line.startswith('- ')] == [
        '- complete: 3 steps', '- ⚠ left its target at 0.2 s', '- ✖ x.mcap: truncated']
    data = json.loads(json.dumps(findings_json(GROUPS)))
    assert data['run <a>'][1] == {'text': 'left its target at 0.2 s', 'level': 'warning', 'values': {'left_at_s': 0.2}}
