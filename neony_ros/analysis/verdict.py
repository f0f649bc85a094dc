"""The verdict: each of the paper's claims beside ours, held or not (pure, stdlib only).

The report's page opens with it, and ``summary.json`` holds it (``verdict``):
:func:`verdict_rows` turns the claims' statistics (``summary.json``'s ``claims``,
:func:`neony_ros.analysis.paper.claims_summary`) into one row per claim and pool, each with

- ``claim``: the paper's figure and what it claims, in words;
- ``paper``: the paper's value as the project's docs quote it (docs/mechanism.md,
  docs/experiment.md, the README), "not given" where they give no number (the paper shows
  Figs. 6, 7 and most of Fig. 2 as plots), with what the paper says in words;
- ``ours``: the mean over seeds with its 95 % interval, and ``seeds``: how many and which;
- ``held_when``: the rule, in words (the targets docs/mechanism.md fixed before its runs; it
  fixes none for the switch, which holds when the paper's value lies in our 95 % interval);
- ``verdict``: ``held``, ``not held``, or ``not measured`` (no seed had the quantity).

The thresholds below are the one place those targets live: the claims' statistics, the
sensitivity maps and ``make chain`` (:mod:`neony_ros.experiments.chain_study`) read them.
"""

import math
from typing import Dict, List, Optional, Sequence

#: Fig. 6: a seed keeps to ``none`` when it chooses it in at least this share of the trials
#: after the onset.
NONE_AT_LEAST = 0.8
#: Fig. 7: a seed walks when it chooses ``walk`` in at least this share of them.
WALK_AT_LEAST = 0.6
#: Figs. 6 and 7 hold when at least this share of the seeds meet their bound (8 of 10).
SEEDS_AT_LEAST = 0.8
#: The chain (elation detected): elated in at most this share of the trials before the onset
#: (mean over seeds), so that elation comes from the walking, not before it.
ELATED_BEFORE_AT_MOST = 0.05
#: The paper's switch: walk overtakes none "after about 13 epochs" of the mature robot.
PAPER_SWITCH_EPOCHS = 13
#: Fig. 2 at the 60 cm ball: each 12-month-old group reaches at time 1 in at least this share
#: of the seeds, the 9-month-olds in at most the next; at times 2-3 the non-walkers in at most
#: the third, each walker group in at least the fourth.
TWELVE_MONTH_TIME1_AT_LEAST = 0.9
NINE_MONTH_TIME1_AT_MOST = 0.3
NON_WALKER_LATER_AT_MOST = 0.3
WALKER_LATER_AT_LEAST = 0.8
#: Fig. 2 as two ratios of the groups' means at 60 cm: the 12-month-olds reach at time 1 at
#: least twice as often as the 9-month-olds, the walkers at times 2-3 at least 1.5 times as
#: often as the non-walkers.
RATIO_12_TO_9_AT_LEAST = 2.0
RATIO_WALKERS_AT_LEAST = 1.5

HELD, NOT_HELD, NOT_MEASURED = 'held', 'not held', 'not measured'

# What the paper says, as the docs quote it (no number where they give none).
_PAPER_FIG6 = 'not given (the robot keeps choosing none)'
_PAPER_FIG7 = 'not given (the robot switches to walking)'
_PAPER_CHAIN = "not given (the paper's simulation forces elation on)"
_PAPER_SWITCH = f'about {PAPER_SWITCH_EPOCHS} epochs after the onset'
_PAPER_FIG2 = {
    ('time1', 'nine_month'): 'not given (fewer than the 12-month-olds)',
    ('time1', 'twelve'): '1.00: all 12-month-olds reached the first time',
    ('later', 'non_walker'): 'not given (only walkers went on reaching)',
    ('later', 'walker'): 'not given (the walkers went on reaching)',
}
_GROUP_WORDS = {'nine_month': '9-month-olds', 'non_walker': '12-month-old non-walkers',
                'walker_with_help': 'walkers with help',
                'walker_without_help': 'walkers without help'}


def seeds_text(seeds: Sequence[int]) -> str:
    """Return seeds as ranges: ``0-4``, ``0-2, 5``; empty for none."""
    seeds = sorted(set(int(s) for s in seeds))
    parts, start = [], None
    for k, s in enumerate(seeds):
        if start is None:
            start = s
        if k + 1 == len(seeds) or seeds[k + 1] != s + 1:
            parts.append(str(start) if start == s else f'{start}-{s}')
            start = None
    return ', '.join(parts)


def _share(stats: Optional[dict]) -> str:
    """'0.990 [0.989, 0.992]' of a mean_ci dict; '–' without a mean."""
    stats = stats or {}
    if stats.get('mean') is None:
        return '–'
    lo, hi = stats.get('ci95') or [None, None]
    return f"{stats['mean']:.3f} [{lo:.3f}, {hi:.3f}]"


def _seeds(listed: Sequence[int], count: Optional[int] = None) -> str:
    n = len(listed) if count is None else count
    shown = seeds_text(listed)
    return f'{n} ({shown})' if shown else str(n)


def _enough(meeting: int, seeds: int) -> bool:
    return seeds > 0 and meeting >= SEEDS_AT_LEAST * seeds - 1e-9


def _row(claim, pool, paper, ours, seeds, held_when, verdict) -> dict:
    return {'claim': claim, 'pool': pool, 'paper': paper, 'ours': ours, 'seeds': seeds,
            'held_when': held_when, 'verdict': verdict}


def _seed_share_row(claim, pool, paper, c, option, bound, key) -> dict:
    stats = c.get(option) or {}
    n, meeting = c.get('seeds', 0), c.get(key)
    if stats.get('mean') is None or meeting is None:
        verdict = NOT_MEASURED
    else:
        verdict = HELD if _enough(meeting, n) else NOT_HELD
    ours = f'{option} {_share(stats)}; {meeting} of {n} seed{"s" if n != 1 else ""} >= {bound:g}'
    rule = (f'{option} in >= {100 * bound:.0f} % of the after-onset trials, in >= '
            f'{100 * SEEDS_AT_LEAST:.0f} % of the seeds')
    return _row(claim, pool, paper, ours, _seeds(c.get('seed_list', []), n), rule, verdict)


def robot_rows(pool: str, c: dict) -> List[dict]:
    """Return the verdict rows of one robot pool, by its condition (none for the other conditions).

    ``no_elation``: Fig. 6; ``elation`` (from the start): Fig. 7 and the switch; ``dynamic``:
    Fig. 7 with elation detected (the chain) and its bound on elation before the onset.
    """
    condition = c.get('condition', pool)
    seeds = _seeds(c.get('seed_list', []), c.get('seeds', 0))
    if condition == 'no_elation':
        return [_seed_share_row('Fig. 6: without elation the robot keeps to none after the '
                                'onset', pool, _PAPER_FIG6, c, 'none', NONE_AT_LEAST,
                                f'seeds_none_at_least_{NONE_AT_LEAST}')]
    if condition == 'elation':
        switch = c.get('walk_overtakes_none_after_epochs') or {}
        n, switched = c.get('seeds', 0), switch.get('seeds_switched', 0)
        lo, hi = (switch.get('ci95') or [None, None])[:2]
        if not n:
            verdict = NOT_MEASURED
        elif switch.get('mean') is None or not _enough(switched, n):
            verdict = NOT_HELD
        else:
            verdict = HELD if lo <= PAPER_SWITCH_EPOCHS <= hi else NOT_HELD
        ours = ('never' if switch.get('mean') is None else
                f"{switch['mean']:.1f} epochs [{lo:.1f}, {hi:.1f}]") + \
            f'; {switched} of {n} seed{"s" if n != 1 else ""} switched'
        rule = (f">= {100 * SEEDS_AT_LEAST:.0f} % of the seeds switch and the paper's "
                f'{PAPER_SWITCH_EPOCHS} epochs lie in our 95 % interval')
        return [
            _seed_share_row("Fig. 7: with elation (forced on, the paper's simulation) the "
                            'robot walks after the onset', pool, _PAPER_FIG7, c, 'walk',
                            WALK_AT_LEAST, f'seeds_walk_at_least_{WALK_AT_LEAST}'),
            _row('The switch: epochs after the onset until walk leads none (3 epochs in a '
                 'row)', pool, _PAPER_SWITCH, ours, seeds, rule, verdict)]
    if condition == 'dynamic':
        before = c.get('elated_before_onset') or {}
        verdict = NOT_MEASURED if before.get('mean') is None else (
            HELD if before['mean'] <= ELATED_BEFORE_AT_MOST else NOT_HELD)
        return [
            _seed_share_row('Fig. 7 with elation detected (the chain): the robot walks after '
                            'the onset', pool, _PAPER_CHAIN, c, 'walk', WALK_AT_LEAST,
                            f'seeds_walk_at_least_{WALK_AT_LEAST}'),
            _row('The chain: elation comes from walking, not before the onset', pool,
                 _PAPER_CHAIN, f'elated in {_share(before)} of the trials before the onset',
                 seeds, f'elated in <= {100 * ELATED_BEFORE_AT_MOST:.0f} % of the trials before '
                 'the onset (mean over seeds)', verdict)]
    return []


def infant_rows(point: str, c: dict) -> List[dict]:
    """Return the verdict rows of Fig. 2 at one grid point: a group and time a row."""
    pool = 'infant' if point == 'all' else f'infant {point}'
    seeds = c.get('seeds', {})
    rows = []
    for group, stats in (c.get('time1_60cm') or {}).items():
        if group == 'nine_month':
            paper, bound, at_most = _PAPER_FIG2[('time1', 'nine_month')], \
                NINE_MONTH_TIME1_AT_MOST, True
        else:
            paper, bound, at_most = _PAPER_FIG2[('time1', 'twelve')], \
                TWELVE_MONTH_TIME1_AT_LEAST, False
        rows.append(_fig2_row(f'Fig. 2, time 1: {_GROUP_WORDS.get(group, group)} reach for the '
                              '60 cm ball', pool, paper, stats, seeds.get(group, []), bound,
                              at_most))
    for group, stats in (c.get('times2_3_60cm') or {}).items():
        if group == 'nine_month':
            continue  # the paper claims nothing of the 9-month-olds' later times
        walker = group != 'non_walker'
        paper = _PAPER_FIG2[('later', 'walker' if walker else 'non_walker')]
        bound = WALKER_LATER_AT_LEAST if walker else NON_WALKER_LATER_AT_MOST
        rows.append(_fig2_row(f'Fig. 2, times 2-3: {_GROUP_WORDS.get(group, group)} '
                              f'{"go on reaching" if walker else "stop reaching"} for the 60 cm '
                              'ball', pool, paper, stats, seeds.get(group, []), bound,
                              not walker))
    return rows


def _fig2_row(claim, pool, paper, stats, listed, bound, at_most) -> dict:
    mean = (stats or {}).get('mean')
    if mean is None:
        verdict = NOT_MEASURED
    else:
        verdict = HELD if (mean <= bound if at_most else mean >= bound) else NOT_HELD
    rule = (f'the reach share (per seed: its share of presentations; mean over seeds) is '
            f'{"<=" if at_most else ">="} {bound:g}')
    return _row(claim, pool, paper, f'reach share {_share(stats)}', _seeds(listed), rule,
                verdict)


def ratio_words(key: str, value) -> str:
    """Say one of Fig. 2's two ratios of the groups' means and its bound, in words."""
    if key == 'ratio_12_to_9_time1':
        what, bound = ('12- / 9-month-olds at time 1', RATIO_12_TO_9_AT_LEAST)
        meaning = 'the 12-month-olds reach at least twice as often as the 9-month-olds'
    else:
        what, bound = ('walkers / non-walkers at times 2-3', RATIO_WALKERS_AT_LEAST)
        meaning = (f'the walkers reach at least {bound:g} times as often as the '
                   'non-walkers')
    if value is None:
        verdict = NOT_MEASURED
    else:
        number = math.inf if value == 'inf' else float(value)
        verdict = HELD if number >= bound else NOT_HELD
    return f'{what}: {value} (held when >= {bound:g}, that is {meaning}): {verdict}'


def verdict_rows(claims: dict) -> List[dict]:
    """Return the verdict rows of a report's claims: robot pools, then the infant points."""
    rows: List[dict] = []
    for pool, c in (claims.get('robot') or {}).items():
        rows.extend(robot_rows(pool, c))
    for point, c in (claims.get('infant') or {}).items():
        rows.extend(infant_rows(point, c))
    return rows


def verdict_counts(rows: Sequence[dict]) -> Dict[str, int]:
    """Return how many rows are held, not held and not measured."""
    return {v: sum(r['verdict'] == v for r in rows) for v in (HELD, NOT_HELD, NOT_MEASURED)}
