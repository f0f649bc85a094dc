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


class Tables(HTMLParser):
    """The page as a reader meets it: title, heading order, every table's rows, the folds.

    ``tables``: ``{id or index: [[cell text, ...], ...]}`` (the header row first);
    ``headings``: ``[(tag, id, text)]`` of h1-h3 in order; ``details``: the text inside each
    ``<details>``; ``title``: the ``<title>``; ``images``: every ``<img>`` src.
    """

    def __init__(self):
        super().__init__()
        self.tables, self.headings, self.details, self.images = {}, [], [], []
        self.title, self._in, self._table, self._row, self._cell = '', [], None, None, None
        self._heading, self._fold = None, None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self._in.append(tag)
        if tag == 'table':
            self._table = attrs.get('id') or len(self.tables)
            self.tables[self._table] = []
        elif tag == 'tr' and self._table is not None:
            self._row = []
        elif tag in ('td', 'th') and self._row is not None:
            self._cell = []
        elif tag in ('h1', 'h2', 'h3'):
            self._heading = [tag, attrs.get('id'), '']
        elif tag == 'details':
            self._fold = []
        elif tag == 'img':
            self.images.append(attrs.get('src'))

    def handle_endtag(self, tag):
        if self._in and self._in[-1] == tag:
            self._in.pop()
        if tag in ('td', 'th') and self._cell is not None:
            self._row.append(''.join(self._cell).strip())
            self._cell = None
        elif tag == 'tr' and self._row is not None:
            self.tables[self._table].append(self._row)
            self._row = None
        elif tag == 'table':
            self._table = None
        elif tag in ('h1', 'h2', 'h3') and self._heading:
            self.headings.append(tuple(self._heading))
            self._heading = None
        elif tag == 'details' and self._fold is not None:
            self.details.append(''.join(self._fold))
            self._fold = None

    def handle_data(self, data):
        if self._in and self._in[-1] == 'title':
            self.title += data
        if self._cell is not None:
            self._cell.append(data)
        if self._heading:
            self._heading[2] += data
        if self._fold is not None:
            self._fold.append(data)

    def records(self, key):
        """Return a table's body rows as dicts of its header."""
        head, *rows = self.tables[key]
        return [dict(zip(head, row)) for row in rows]


def parse_tables(text: str) -> Tables:
    """Parse a page (or a browser's dump of it) into :class:`Tables`."""
    page = Tables()
    page.feed(text)
    return page


def write_sample_report(out: Path) -> list:
    """Write the report of two robot conditions and the four infant groups into ``out``.

    Robot: 3 seeds each, elation's with a parameter changed; infant: 2 seeds a group. Return
    the files written, the page last.
    """
    robot = [synthetic_run('no_elation', s, walk_after=False) for s in range(3)] + \
        [synthetic_run('elation', s) for s in range(3)]
    for run in robot[3:]:
        run.params['decision'] = {'ros__parameters': {'learning_rate': 0.25}}
    infants = [infant_run(g, [100, 100 * (g != 'non_walker'), 0], s)
               for g in GROUPS for s in range(2)]
    return write_figures(robot + infants, out, command='neony_report runs/x-* --out report')


@pytest.fixture(scope='module')
def report(sample_report):
    """:func:`write_sample_report`'s files (conftest's session fixture); its page parsed."""
    out, written = sample_report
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


def test_the_title_says_which_protocols_conditions_groups_and_seeds_ran(report):
    out, _, text, _ = report
    page = parse_tables(text)
    said = ('robot no_elation, elation (3 seeds each: 0-2; 6 epochs) · infant nine_month, '
            'non_walker, walker_with_help, walker_without_help (2 seeds each: 0-1)')
    assert page.title == said and page.headings[0] == ('h1', None, said)


def test_the_page_opens_with_the_verdict_each_claim_beside_the_papers_value(report):
    out, _, text, _ = report
    page = parse_tables(text)
    assert page.headings[1][:2] == ('h2', 'verdict')
    assert list(page.tables)[0] == 'verdict-table'  # the first table a reader meets
    rows = page.records('verdict-table')
    said = json.loads((out / 'summary.json').read_text())['verdict']
    assert [r['verdict'] for r in rows] == [r['verdict'] for r in said]
    by_claim = {(r["the paper's claim"], r['pool']): r for r in rows}
    fig6 = by_claim[('Fig. 6: without elation the robot keeps to none after the onset',
                     'no_elation')]
    assert fig6['verdict'] == 'held' and fig6['seeds (n and which)'] == '3 (0-2)'
    assert fig6['ours (mean [95 % interval])'].startswith('none 1.000 [1.000, 1.000]')
    switch = by_claim[('The switch: epochs after the onset until walk leads none (3 epochs in '
                       'a row)', 'elation')]
    assert switch["the paper's value"] == 'about 13 epochs after the onset'
    assert switch['verdict'] == 'not held'  # these runs switch at once, not after 13 epochs
    twelve = by_claim[('Fig. 2, time 1: walkers with help reach for the 60 cm ball', 'infant')]
    assert twelve["the paper's value"].startswith('1.00: all') and twelve['verdict'] == 'held'
    assert all(r['held when'] for r in rows)


def test_the_command_line_is_folded_away_and_the_ratios_are_said_in_words(report):
    out, _, text, _ = report
    page = parse_tables(text)
    assert page.details == ['The command line (3 arguments)neony_report runs/x-* --out report']
    assert text.count('neony_report runs/x-*') == 1
    seen = unescape(re.sub(r'<[^>]+>', '', text))
    assert 'claim: ≥' not in seen
    assert 'the 12-month-olds reach at least twice as often as the 9-month-olds' in seen


def test_infant_runs_show_their_group_and_trials_not_a_condition_or_epochs(report):
    out, _, text, _ = report
    page = parse_tables(text)
    heads = {tuple(rows[0]) for key, rows in page.tables.items() if rows and rows[0][0] == 'run'}
    infant = next(h for h in heads if 'history_trials' in h)
    robot = next(h for h in heads if 'after_onset_walk' in h)
    assert {'group', 'trials'} <= set(infant)
    assert not {'condition', 'epochs', 'after_onset_walk'} & set(infant)
    assert {'condition', 'epochs'} <= set(robot)
