"""neony_report's page, REPORT/index.html: self-contained, every figure and claim on it."""

from html import unescape
from html.parser import HTMLParser
import json
from pathlib import Path
import re
from urllib.parse import unquote

import pytest
from test_paper_figures import infant_run
from test_report import synthetic_run

from neony_ros.analysis.report import write_figures

GROUPS = ('nine_month', 'non_walker', 'walker_with_help', 'walker_without_help')


class Page(HTMLParser):
    """What a browser would fetch or follow (src, href), and the text a reader sees."""

    def __init__(self):
        super().__init__()
        self.links, self.images, self.ids, self.text = [], [], set(), []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if 'id' in attrs:
            self.ids.add(attrs['id'])
        if tag == 'img':
            self.images.append(attrs.get('src'))
        for name in ('src', 'href'):
            if name in attrs:
                self.links.append(attrs[name])

    def handle_data(self, data):
        self.text.append(data)


@pytest.fixture(scope='module')
def report(tmp_path_factory):
    """Write the report of two robot conditions and the four infant groups; parse its page.

    Robot: 3 seeds each, elation's with a parameter changed; infant: 2 seeds a group.
    """
    out = tmp_path_factory.mktemp('report')
    robot = [synthetic_run('no_elation', s, walk_after=False) for s in range(3)] + \
        [synthetic_run('elation', s) for s in range(3)]
    for run in robot[3:]:
        run.params['decision'] = {'ros__parameters': {'learning_rate': 0.25}}
    infants = [infant_run(g, [100, 100 * (g != 'non_walker'), 0], s)
               for g in GROUPS for s in range(2)]
    written = write_figures(robot + infants, out, command='neony_report runs/x-* --out report')
    page = Page()
    text = (out / 'index.html').read_text(encoding='utf-8')
    page.feed(text)
    return out, written, text, page


def test_the_page_is_written_last_and_listed_with_the_files(report):
    out, written, _, _ = report
    assert written[-1] == out / 'index.html'
    assert {p.name for p in written} >= {'summary.csv', 'summary.json', 'parameters.csv'}


def test_every_link_and_image_resolves_in_the_report_folder_and_nothing_is_remote(report):
    out, _, text, page = report
    assert page.links and page.images
    for target in page.links:
        if target.startswith('data:'):
            continue
        if target.startswith('#'):
            assert target[1:] in page.ids, f'{target}: no such anchor on the page'
            continue
        assert '://' not in target and not target.startswith('/'), target
        assert (out / unquote(target)).is_file(), f'{target} is not a file of {out}'
    assert not re.search(r'https?://', text, re.IGNORECASE)
    assert not re.search(r'<(script|link|iframe)\b', text, re.IGNORECASE)


def test_every_figure_written_is_on_the_page_with_a_caption(report):
    out, written, text, page = report
    figures = [p.name for p in written if p.suffix == '.png']
    assert {'choices_elation.png', 'choices_no_elation.png', 'fig2_paper.png'} <= set(figures)
    shown = {unquote(src) for src in page.images}
    assert set(figures) <= shown
    captions = re.findall(r'<figcaption><b>([^<]+)</b>: ([^<]+)</figcaption>', unescape(text))
    assert {name for name, _ in captions} == set(figures)
    assert all(len(caption) > 40 for _, caption in captions)
    assert "(the paper's Fig. 7)" in dict(captions)['choices_elation.png']


def test_the_claims_appear_with_their_intervals_n_and_seeds(report):
    out, _, _, page = report
    seen = ''.join(page.text)
    claims = json.loads((out / 'summary.json').read_text())['claims']
    elation = claims['robot']['elation']
    walk = elation['walk']
    assert f"[{walk['ci95'][0]}, {walk['ci95'][1]}]" in seen
    assert '3 seeds (0, 1, 2)' in seen
    none = claims['robot']['no_elation']['none']
    assert f"{none['mean']}" in seen and none['n'] == 3
    infant = claims['infant']['all']
    t1 = infant['time1_60cm']['nine_month']
    assert f"[{t1['ci95'][0]}, {t1['ci95'][1]}]" in seen
    assert f"walkers / non-walkers at times 2-3: {infant['ratio_walkers_to_non_walkers']}" in seen


def test_the_page_has_each_pools_parameter_set_the_runs_table_the_date_and_command(report):
    out, _, text, page = report
    seen = ''.join(page.text)
    for section in ('claims', 'figures', 'parameters', 'runs', 'files'):
        assert section in page.ids and f'href="#{section}"' in text
    assert 'decision.learning_rate = 0.25' in seen  # elation's pool changed it
    assert 'every code default' in seen             # no_elation's did not
    assert 'parameters.csv' in page.links and 'summary.csv' in page.links
    rows = (out / 'summary.csv').read_text().splitlines()
    assert text.count('<tr>') >= len(rows)
    for name in ('robot-elation-seed2', 'infant-walker_with_help-seed1'):
        assert name in seen
    assert 'neony_report runs/x-* --out report' in seen
    assert re.search(r'Written \d{4}-\d\d-\d\dT\d\d:\d\d:\d\d', seen)


def test_neony_report_prints_the_page_last(capsys, tmp_path):
    from test_report import report_cli, synthetic_messages, write_run_folder
    run = write_run_folder(tmp_path / 'robot-elation-seed0', synthetic_messages('elation', 0),
                           params={'experimenter': {'ros__parameters': {
                               'epochs': 6, 'onset_epoch': 3, 'condition': 'elation'}}})
    code, out, err = report_cli(capsys, run, '--out', tmp_path / 'r')
    assert code == 0 and err == []
    assert out[-1] == f'neony_report: wrote {tmp_path / "r" / "index.html"}'
    page = (tmp_path / 'r' / 'index.html').read_text()
    assert f'neony_report {run} --out {tmp_path / "r"}' in page
    assert all(Path(line.split('wrote ', 1)[1]).is_file() for line in out if 'wrote ' in line)
