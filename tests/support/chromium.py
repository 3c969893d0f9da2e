"""Headless Chromium (Debian's ``chromium``) for the tests that look at a page as a reader does.

:func:`screenshot` writes what a window of a given size shows; :func:`element_boxes` loads the
page in the same window and returns the layout boxes of the elements a CSS selector matches, in
page coordinates (px from the top left of the page), read from the DOM after the load event.
Without Chromium the tests fail with a message saying how to install it (``.ci/run`` installs it).
"""
from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

#: A first screen: the window of a laptop browser.
WINDOW_PX = (1400, 900)
TIMEOUT_S = 120

_BOXES_SCRIPT = """<script>window.addEventListener('load', () => {
  const boxes = [...document.querySelectorAll(%s)].map(e => {
    const r = e.getBoundingClientRect();
    const group = e.closest('[data-group]');
    return {group: group ? group.dataset.group : '', text: e.textContent,
            top: r.top + scrollY, bottom: r.bottom + scrollY, left: r.left + scrollX, right: r.right + scrollX};
  });
  const out = document.createElement('pre');
  out.id = 'element-boxes';
  out.textContent = JSON.stringify({width: innerWidth, boxes});
  document.body.appendChild(out);
});</script>"""


def chromium() -> str:
    """The Chromium executable; fails the test (not a skip) where it is not installed."""
    path = shutil.which('chromium') or shutil.which('chromium-browser')
    if path is None:
        pytest.fail('headless Chromium is needed for this test and is not installed: '
                    'apt-get install -y chromium (.ci/run installs it)')
    return path


def _run(page: Path, *options: str, size: tuple[int, int] = WINDOW_PX) -> str:
    with tempfile.TemporaryDirectory(prefix='chromium-profile-') as profile:
        done = subprocess.run([chromium(), '--headless', '--no-sandbox', '--disable-gpu', '--hide-scrollbars',
                               '--no-first-run', f'--user-data-dir={profile}', f'--window-size={size[0]},{size[1]}',
                               '--virtual-time-budget=10000', *options, page.resolve().as_uri()],
                              capture_output=True, text=True, timeout=TIMEOUT_S, check=False)
    assert done.returncode == 0, f'chromium failed ({done.returncode}): {done.stderr[-2000:]}'
    return done.stdout


def screenshot(page: Path, png: Path, size: tuple[int, int] = WINDOW_PX) -> Path:
    """A PNG of what a ``size`` (px) window shows of ``page`` (its top)."""
    _run(page, f'--screenshot={png.resolve()}', size=size)
    assert png.exists(), f'chromium wrote no screenshot of {page}'
    return png


def element_boxes(page: Path, selector: str, size: tuple[int, int] = WINDOW_PX) -> tuple[int, list[dict]]:
    """(layout width px, boxes) of the elements matching ``selector`` in ``page`` shown in a ``size`` window.

    Each box: ``group`` (the ``data-group`` of its nearest ancestor that has one), ``text``, and
    ``top``, ``bottom``, ``left``, ``right`` in px from the page's top left.
    """
    with tempfile.TemporaryDirectory(prefix='boxes-') as tmp:
        probe = Path(tmp) / page.name  # beside nothing: the page is self-contained
        text = page.read_text(encoding='utf-8')
        probe.write_text(text.replace('</body>', _BOXES_SCRIPT % json.dumps(selector) + '</body>'), encoding='utf-8')
        dom = _run(probe, '--dump-dom', size=size)
    found = re.search(r'<pre id="element-boxes">(.*?)</pre>', dom, re.S)
    assert found, 'the page did not finish loading in headless Chromium'
    data = json.loads(html.unescape(found.group(1)))
    return data['width'], data['boxes']
