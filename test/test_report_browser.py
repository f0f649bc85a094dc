"""The report's page in a real browser: headless Chromium renders index.html; its verdict is read.

Chromium is Debian's package (``make setup`` installs it with apt-get when it can); without
/usr/bin/chromium these tests are skipped, saying so. The machine may have no network: the
flags keep Chromium from reaching out (background networking, component updates, sync, QUIC).
"""

import json
import os
from pathlib import Path
import subprocess
import tempfile
from urllib.parse import unquote

import pytest
from test_report_html import parse_tables

CHROMIUM = '/usr/bin/chromium'
pytestmark = pytest.mark.skipif(
    not os.path.exists(CHROMIUM),
    reason=f'no {CHROMIUM}: the page is not rendered in a browser (make setup installs '
           "Debian's chromium with apt-get when run as root)")

FLAGS = ('--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
         '--disable-background-networking', '--disable-component-update', '--disable-sync')


def dump_dom(page: Path, *extra: str) -> str:
    """Return the DOM Chromium builds from ``page`` (a file), in a fresh profile."""
    with tempfile.TemporaryDirectory(prefix='neony-chromium-') as profile:
        result = subprocess.run([CHROMIUM, *FLAGS, f'--user-data-dir={profile}', *extra,
                                 '--dump-dom', page.resolve().as_uri()],
                                capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    return result.stdout


@pytest.fixture(scope='module')
def rendered(sample_report):
    out, _ = sample_report  # write_sample_report's files, shared with test_report_html
    return out, dump_dom(out / 'index.html')


def test_the_browser_shows_the_verdict_table_first_with_every_claim_and_verdict(rendered):
    out, dom = rendered
    page = parse_tables(dom)
    assert page.title.startswith('robot no_elation, elation (3 seeds each')
    assert list(page.tables)[0] == 'verdict-table'
    shown = page.records('verdict-table')
    said = json.loads((out / 'summary.json').read_text())['verdict']
    assert [(r["the paper's claim"], r['pool'], r['verdict']) for r in shown] == [
        (r['claim'], r['pool'], r['verdict']) for r in said]
    assert {r['verdict'] for r in shown} == {'held', 'not held'}
    switch = next(r for r in shown if r["the paper's claim"].startswith('The switch'))
    assert switch["the paper's value"] == 'about 13 epochs after the onset'


def test_every_image_the_browser_meets_is_a_file_of_the_report_and_loads(rendered):
    out, dom = rendered
    images = parse_tables(dom).images
    assert len(images) >= 8
    assert all((out / unquote(src)).is_file() for src in images), images
    # A copy of the page that writes each image's decoded width into the DOM once loaded.
    probe = out / 'probe.html'
    probe.write_text((out / 'index.html').read_text().replace(
        '</body>', '<script>addEventListener("load", () => document.body.setAttribute('
        '"data-widths", [...document.images].map(i => i.naturalWidth).join(",")))</script>'
        '</body>'))
    widths = parse_widths(dump_dom(probe, '--virtual-time-budget=10000'))
    assert len(widths) == len(images) and all(w > 0 for w in widths), widths


def parse_widths(dom: str) -> list:
    """Return the widths the probe page wrote (``data-widths`` of ``<body>``)."""
    from html.parser import HTMLParser

    class Body(HTMLParser):
        widths = None

        def handle_starttag(self, tag, attrs):
            if tag == 'body':
                self.widths = dict(attrs).get('data-widths')
    body = Body()
    body.feed(dom)
    assert body.widths is not None, 'the probe page never finished loading'
    return [int(w) for w in body.widths.split(',')]
