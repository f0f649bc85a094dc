"""The report's one page of results: ``REPORT/index.html`` (stdlib only, no rclpy).

:func:`write_page` writes a self-contained page next to the figures and tables it shows: no
server, no network, no external asset. The figures are relative links to the PNGs in the same
folder, the CSS is inline, and nothing on the page is an ``http(s)://`` URL. Its title says
what ran (:func:`page_title`: protocols, conditions or groups, seeds); its first screen is the
verdict (:mod:`neony_ros.analysis.verdict`: each of the paper's claims, the paper's value, ours
with its interval and seeds, held or not; table ``id="verdict-table"``), the command line
folded away under it. Then the claims in full (``summary.json``'s ``claims``: mean, 95 %
interval, n and seeds), every figure with a caption, each pool's parameter set (the values
that differ from the code defaults, :func:`neony_ros.analysis.paper.parameter_set`), the runs
tables (``summary.csv``'s rows, robot and infant runs each with their own columns) and every
file written.
"""

from datetime import datetime
import html
from pathlib import Path
from typing import Dict, Optional, Sequence
from urllib.parse import quote

from neony_ros.analysis.verdict import (
    NONE_AT_LEAST,
    PAPER_SWITCH_EPOCHS,
    ratio_words,
    seeds_text,
    verdict_counts,
    verdict_rows,
    WALK_AT_LEAST,
)

PAGE = 'index.html'

_CSS = """
body { font-family: sans-serif; margin: 1.5em auto; max-width: 1200px; padding: 0 1em;
       color: #222; line-height: 1.4; }
h1 { margin-bottom: 0.2em; } h2 { border-bottom: 1px solid #ccc; margin-top: 1.8em; }
nav a { margin-right: 1em; }
table { border-collapse: collapse; margin: 0.5em 0 1em; font-size: 0.85em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: right; }
th:first-child, td:first-child { text-align: left; }
th { background: #f2f2f2; }
.wide { overflow-x: auto; }
figure { margin: 1em 0 2em; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #444; max-width: 60em; }
code { background: #f5f5f5; padding: 0 0.2em; } .note { color: #8a4b00; }
#verdict-table td, #verdict-table th { text-align: left; vertical-align: top; }
#verdict-table td:last-child { white-space: nowrap; }
td.held { background: #e3f4e1; font-weight: bold; }
td.not-held { background: #fbe3e1; font-weight: bold; } td.not-measured { color: #777; }
details { margin: 0.5em 0; } details code { word-break: break-all; }
"""

# What each figure shows; choices_<pool>.png is captioned per pool (see :func:`caption`).
CAPTIONS = {
    'conditions.png': "Every robot pool's choice shares per epoch side by side, on the same "
                      'axes (a sweep: one row per grid point, one column per condition).',
    'affect.png': 'Top: frustration after each trial (mean over seeds, 95 % band); middle: the '
                  '% of seeds elated after each trial; bottom: per epoch, the % of trials '
                  'decided while elated (dotted: the walking onset).',
    'walking_success.png': 'Per epoch, the % of walk trials that succeeded (the walk reached '
                           'its goal and the reach after it touched the ball), mean over the '
                           'seeds that walked with 95 % bands; epochs without a walk are gaps.',
    'q_values.png': 'The decision Q-values at the end of the runs: per decision state the runs '
                    'decided in (labelled by the torso-object distances it covers) and option, '
                    'mean over seeds with 95 % intervals.',
    'q_far_walk.png': 'Q(far, walk), the value of walking when the object is far, after each '
                      'trial: per pool, mean over seeds with its 95 % band; dashed: the walking '
                      "onset. Without elation the young robot's failed walks push it down "
                      'before the onset; with elation it stays at 0 until walking pays.',
    'fig2_infant.png': 'Infant protocol: the % of presentations with a reach per ball distance, '
                       'one line per time (1-3), mean over seeds with 95 % intervals (Fig. 2).',
    'choices_after_onset.png': "Fig. 6/7 as the paper plots them: each choice's share from the "
                               'first mature epoch on, per pool (95 % bands); dotted: the mean '
                               'number of epochs until walk leads none three epochs in a row; '
                               f"dash-dot (elation): the paper's switch, about "
                               f'{PAPER_SWITCH_EPOCHS} epochs.',
    'fig2_paper.png': 'Fig. 2 as the paper draws it: the % of presentations with a reach to the '
                      '60 cm ball at time 1-3, one line per group (95 % intervals); right: the '
                      'far distances (47, 60, 70 cm) pooled.',
    'sensitivity_robot.png': "Over the sweep's grid, per condition: the after-onset walk share "
                             '(mean over seeds) and how many seeds meet the claim.',
    'sensitivity_infant.png': "Over the sweep's grid: Fig. 2's two ratios at 60 cm, walkers / "
                              'non-walkers at times 2-3 and 12- / 9-month-olds at time 1 '
                              '(colour capped at 4).',
}

_PAPER_FIGURE = {'no_elation': " (the paper's Fig. 6)", 'elation': " (the paper's Fig. 7)"}


def esc(value) -> str:
    """Return ``value`` as HTML text (None as a dash)."""
    return '–' if value is None else html.escape(str(value))


def link(name: str, text: Optional[str] = None) -> str:
    """Return an ``<a>`` to a file of the report's own folder (a relative link)."""
    return f'<a href="{html.escape(quote(name))}">{esc(text or name)}</a>'


def caption(name: str, pools: Dict[str, list]) -> str:
    """Say what the figure file ``name`` shows; ``pools`` are the report's robot pools."""
    if name in CAPTIONS:
        return CAPTIONS[name]
    for pool, runs in pools.items():
        if name == f'choices_{pool.replace(" ", "_")}.png':
            seeds = len(runs)
            return (f'{pool}{_PAPER_FIGURE.get(pool, "")}: the % of trials choosing reach, walk '
                    f'and none per epoch, mean over {seeds} seed{"s" if seeds != 1 else ""} '
                    f'with 95 % t-interval bands; dashed: the walking onset (after epoch '
                    f'{runs[0].onset_epoch}).')
    return f'{name}.'


class _Raw(str):
    """A table cell that is already HTML."""


def _table(head: Sequence[str], rows: Sequence[Sequence], wide: bool = False) -> str:
    cells = ''.join(f'<th>{esc(h)}</th>' for h in head)
    body = ''.join('<tr>' + ''.join(f'<td>{c if isinstance(c, _Raw) else esc(c)}</td>'
                                    for c in row) + '</tr>' for row in rows)
    table = f'<table><thead><tr>{cells}</tr></thead><tbody>{body}</tbody></table>'
    return f'<div class="wide">{table}</div>' if wide else table


def _interval(stats: Optional[dict]) -> tuple:
    """(mean, '[lo, hi]', n) of a :func:`neony_ros.analysis.stats.mean_ci` dict."""
    stats = stats or {}
    lo, hi = (stats.get('ci95') or [None, None])[:2]
    ci = None if lo is None or hi is None else f'[{lo}, {hi}]'
    return stats.get('mean'), ci, stats.get('n')


_ROBOT_QUANTITIES = (
    ('walk', 'after-onset share of walk (per seed: mean over the mature epochs)'),
    ('none', 'after-onset share of none'),
    ('elated_before_onset', 'share of trials decided elated before the onset'),
    ('elated_after_onset', 'share of trials decided elated after the onset'),
    ('walk_overtakes_none_after_epochs', 'epochs after the onset until walk leads none '
                                         '(n: seeds that switched)'),
)


def robot_claims_html(name: str, claims: dict) -> str:
    """Return one robot pool's claims: a table of mean, 95 % interval and n, and its seeds."""
    rows = [(label, *_interval(claims.get(key))) for key, label in _ROBOT_QUANTITIES]
    seeds = claims.get('seeds', 0)
    walk, none = f'seeds_walk_at_least_{WALK_AT_LEAST}', f'seeds_none_at_least_{NONE_AT_LEAST}'
    facts = (f"{esc(seeds)} seeds ({esc(', '.join(str(s) for s in claims.get('seed_list', [])))}"
             f"), {esc(claims.get('epochs'))} epochs, walking onset after epoch "
             f"{esc(claims.get('onset_epoch'))}; seeds with walk ≥ {WALK_AT_LEAST:g}: "
             f"{esc(claims.get(walk))}/{esc(seeds)}, with none ≥ {NONE_AT_LEAST:g}: "
             f"{esc(claims.get(none))}/{esc(seeds)}.")
    return (f'<h3>{esc(name)}</h3><p>{facts}</p>'
            + _table(('quantity', 'mean', '95 % interval', 'n'), rows))


def infant_claims_html(point: str, claims: dict) -> str:
    """Return one infant grid point's claims: the 60 cm reach rates per group, the two ratios."""
    seeds = claims.get('seeds', {})
    rows = []
    for group in dict.fromkeys([*claims.get('time1_60cm', {}), *claims.get('times2_3_60cm', {})]):
        t1 = _interval(claims.get('time1_60cm', {}).get(group))
        later = _interval(claims.get('times2_3_60cm', {}).get(group))
        listed = ', '.join(str(s) for s in seeds.get(group, []))
        rows.append((group, *t1, *later, f'{len(seeds.get(group, []))} ({listed})'))
    table = _table(('group', 'time 1: mean', '95 % interval', 'n', 'times 2-3: mean',
                    '95 % interval', 'n', 'seeds'), rows)
    ratios = '; '.join(esc(ratio_words(key, claims.get(key))) for key in (
        'ratio_12_to_9_time1', 'ratio_walkers_to_non_walkers')) + '.'
    title = 'infant protocol' if point == 'all' else f'infant protocol, {point}'
    return (f'<h3>{esc(title)}</h3><p>Share of presentations with a reach to the 60 cm ball.'
            f'</p>{table}<p>Ratios of the means: {ratios}</p>')


def unfinished_note(runs: Sequence[str]) -> str:
    """Return the mark of a pool that counts runs that did not finish (--include-unfinished)."""
    return (f'<p class="note">Counts {len(runs)} unfinished run(s) (finished=False): '
            f'{esc(", ".join(runs))}.</p>') if runs else ''


def claims_html(claims: dict, unfinished: Optional[Dict[str, list]] = None) -> str:
    """Return the claims section: every robot pool's, every infant grid point's.

    ``unfinished``: per pool (robot pools by name, infant ones as ``infant <point>``), the
    unfinished runs it counts; each such pool is marked.
    """
    unfinished = unfinished or {}
    parts = [robot_claims_html(name, c) + unfinished_note(unfinished.get(name, []))
             for name, c in claims.get('robot', {}).items()]
    parts += [infant_claims_html(point, c) + unfinished_note(unfinished.get(f'infant {point}',
                                                                            []))
              for point, c in claims.get('infant', {}).items()]
    return ''.join(parts) or '<p>No pool with trials: no claim to state.</p>'


def parameters_html(claims: dict, unfinished: Optional[Dict[str, list]] = None) -> str:
    """Return each pool's parameter set (values that differ from the code defaults).

    A pool that counts unfinished runs (``unfinished``, as :func:`claims_html`) says so.
    """
    unfinished = unfinished or {}

    def pool(name, key):
        return name + (' (counts unfinished runs)' if unfinished.get(key) else '')

    sets = [(pool(name, name), c.get('parameters') or {})
            for name, c in claims.get('robot', {}).items()]
    sets += [(pool(f'infant {point}' if point != 'all' else 'infant protocol',
                   f'infant {point}'), c.get('parameters') or {})
             for point, c in claims.get('infant', {}).items()]
    rows = [(name, _Raw('every code default' if not values else '<br>'.join(
        f'<code>{esc(k)}</code> = {esc(v)}' for k, v in values.items()))) for name, values in sets]
    intro = ('<p>Per pool, the model parameters its (first) run set away from the code '
             "defaults; every run's every value is in " + link('parameters.csv') + '.</p>')
    return intro + (_table(('pool', 'parameters that differ from the defaults'), rows)
                    if rows else '')


def figures_html(figures: Sequence[Path], pools: Dict[str, list]) -> str:
    """Return every figure, linked to its PNG, with its caption."""
    parts = []
    for path in figures:
        name = Path(path).name
        src = html.escape(quote(name))
        parts.append(f'<figure id="{html.escape(Path(name).stem)}"><a href="{src}"><img '
                     f'src="{src}" alt="{esc(name)}"></a><figcaption><b>{esc(name)}</b>: '
                     f'{esc(caption(name, pools))}</figcaption></figure>')
    return ''.join(parts) or '<p>No figure: no run had trials.</p>'


_VERDICT_COLUMNS = (('claim', "the paper's claim"), ('pool', 'pool'),
                    ('paper', "the paper's value"), ('ours', 'ours (mean [95 % interval])'),
                    ('seeds', 'seeds (n and which)'), ('held_when', 'held when'),
                    ('verdict', 'verdict'))


def verdict_html(rows: Sequence[dict]) -> str:
    """Return the verdict table (``id="verdict-table"``) and a line counting its verdicts."""
    if not rows:
        return ('<p>No claim of the paper applies to these runs (its claims are about the '
                'robot conditions no_elation, elation and dynamic and the infant groups).</p>')
    counts = verdict_counts(rows)
    said = ', '.join(f'{n} {v}' for v, n in counts.items() if n)
    head = ''.join(f'<th>{esc(title)}</th>' for _, title in _VERDICT_COLUMNS)
    body = []
    for row in rows:
        cells = [f'<td>{esc(row[key])}</td>' for key, _ in _VERDICT_COLUMNS[:-1]]
        verdict = row['verdict']
        cells.append(f'<td class="{verdict.replace(" ", "-")}">{esc(verdict)}</td>')
        body.append('<tr>' + ''.join(cells) + '</tr>')
    intro = (f"<p>{esc(said)}. Each claim of the paper beside ours: the paper's value as the "
             'docs quote it ("not given" where the paper gives no number, with what it says), '
             'ours as the mean over seeds with its 95 % t-interval, and the rule that makes it '
             'held (the targets of docs/mechanism.md, fixed before its runs; the docs fix none '
             "for the switch, which holds when the paper's value lies in our interval).</p>")
    return (intro + '<div class="wide"><table id="verdict-table"><thead><tr>' + head
            + '</tr></thead><tbody>' + ''.join(body) + '</tbody></table></div>')


def page_title(rows: Sequence[dict]) -> str:
    """Say what ran: per protocol its conditions or groups, the seeds and (robot) the epochs."""
    parts = []
    for protocol in dict.fromkeys(r.get('protocol') for r in rows):
        mine = [r for r in rows if r.get('protocol') == protocol]
        pools: Dict[str, list] = {}
        for r in mine:
            grid = r.get('grid') or ''
            name = r.get('group') or '?'
            name = name[:-len(grid)].strip() if grid and name.endswith(grid) else name
            if protocol == 'infant' and name.startswith('infant '):
                name = name[len('infant '):]
            pools.setdefault(name, []).append(r)
        counts = sorted({len(v) for v in pools.values()})
        seeds = seeds_text([r['seed'] for r in mine if r.get('seed') is not None])
        each = (f'{counts[0]} seed{"s" if counts[0] != 1 else ""} each' if len(counts) == 1
                else f'{counts[0]}-{counts[-1]} seeds a pool')
        facts = [f'{each}{": " + seeds if seeds else ""}']
        points = {r.get('grid') for r in mine if r.get('grid')}
        if points:
            facts.append(f'{len(points)} grid points')
        epochs = sorted({r['epochs'] for r in mine if r.get('epochs')})
        if epochs:
            span = str(epochs[0]) if len(epochs) == 1 else f'{epochs[0]}-{epochs[-1]}'
            facts.append(f'{span} epochs')
        parts.append(f'{protocol} {", ".join(pools)} ({"; ".join(facts)})')
    return ' · '.join(parts) or 'no run'


def runs_html(rows: Sequence[dict]) -> str:
    """Return the runs tables: summary.csv's rows, one table per protocol with its columns."""
    parts = []
    for protocol in dict.fromkeys(r.get('protocol') for r in rows):
        mine = [r for r in rows if r.get('protocol') == protocol]
        columns = list(dict.fromkeys(k for row in mine for k in row))
        parts.append(f'<h3>{esc(protocol)} runs ({len(mine)})</h3>'
                     + _table(columns, [[row.get(c) for c in columns] for row in mine],
                              wide=True))
    return ''.join(parts)


def write_page(out: Path, written: Sequence[Path], rows: Sequence[dict], claims: dict,
               pools: Dict[str, list], command: Optional[str] = None,
               notes: Sequence[str] = (), unfinished: Optional[Dict[str, list]] = None,
               verdict: Optional[Sequence[dict]] = None) -> Path:
    """Write ``out/index.html`` showing the report's files; return its path.

    ``written``: the files already in ``out`` (the PNGs become the figures section, the rest
    the files section); ``rows``: summary.csv's rows; ``claims``: summary.json's ``claims``;
    ``pools``: the robot pools (pool name -> runs) for the choice figures' captions;
    ``command``: the command line (None: not shown); ``notes``: lines the report said;
    ``unfinished``: the pools that count unfinished runs and those runs (marked in the claims
    and parameter tables; the runs table has its ``finished`` column); ``verdict``: the
    verdict rows (None: :func:`neony_ros.analysis.verdict.verdict_rows` of ``claims``).
    """
    out = Path(out)
    figures = [p for p in written if Path(p).suffix == '.png']
    when = datetime.now().astimezone().isoformat(timespec='seconds')
    title = page_title(rows)
    verdict = verdict_rows(claims) if verdict is None else verdict
    head = [f'<p>Written {esc(when)} from {len(rows)} run{"s" if len(rows) != 1 else ""}.</p>']
    top = [verdict_html(verdict)]
    if command:
        given = len(command.split()) - 1
        top.append(f'<details><summary>The command line ({given} argument'
                   f'{"s" if given != 1 else ""})</summary>'
                   f'<p><code>{esc(command)}</code></p></details>')
    top += [f'<p class="note">{esc(n)}</p>' for n in notes]
    files = ', '.join(link(Path(p).name) for p in written)
    sections = [
        ('verdict', "The paper's claims against ours", ''.join(top)),
        ('claims', 'Claims', '<p>Mean over seeds with its 95 % t-interval (shares clipped to '
         '0-1) and n, the seeds it counted (' + link('summary.json') + ', <code>claims</code>).'
         '</p>' + claims_html(claims, unfinished)),
        ('figures', 'Figures', figures_html(figures, pools)),
        ('parameters', 'Parameter sets', parameters_html(claims, unfinished)),
        ('runs', 'Runs', '<p>One row per run, as in ' + link('summary.csv') + '.</p>'
         + runs_html(rows)),
        ('files', 'Files', f'<p>{files}</p>'),
    ]
    nav = ' '.join(f'<a href="#{key}">{esc(name)}</a>' for key, name, _ in sections)
    body = ''.join(f'<h2 id="{key}">{esc(name)}</h2>{content}'
                   for key, name, content in sections)
    page = ('<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            '<meta name="viewport" content="width=device-width, initial-scale=1">'
            f'<title>{esc(title)}</title><style>{_CSS}</style></head>'
            f'<body><h1>{esc(title)}</h1>{"".join(head)}<nav>{nav}</nav>{body}</body></html>\n')
    path = out / PAGE
    path.write_text(page, encoding='utf-8')
    return path
