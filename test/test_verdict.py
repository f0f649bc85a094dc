"""The verdict of the report's page: each paper claim held or not by the rule it states."""

from neony_ros.analysis.verdict import (
    HELD,
    infant_rows,
    NOT_HELD,
    NOT_MEASURED,
    ratio_words,
    robot_rows,
    seeds_text,
    verdict_rows,
)


def _robot(condition, seeds=10, meeting=8, switch=None, elated_before=0.0):
    """Return a robot pool's claims as summary.json has them (switch: (mean, lo, hi, switched))."""
    mean, lo, hi, switched = switch or (None, None, None, 0)
    return {'condition': condition, 'seeds': seeds, 'seed_list': list(range(seeds)),
            'walk': {'mean': 0.7, 'ci95': [0.6, 0.8], 'n': seeds},
            'none': {'mean': 0.9, 'ci95': [0.85, 0.95], 'n': seeds},
            'seeds_walk_at_least_0.6': meeting, 'seeds_none_at_least_0.8': meeting,
            'elated_before_onset': {'mean': elated_before, 'ci95': [0.0, elated_before],
                                    'n': seeds},
            'walk_overtakes_none_after_epochs': {'mean': mean, 'ci95': [lo, hi],
                                                 'n': switched, 'seeds_switched': switched}}


def test_fig6_and_fig7_hold_when_8_of_10_seeds_meet_their_bound_and_not_with_7():
    assert robot_rows('no_elation', _robot('no_elation', meeting=8))[0]['verdict'] == HELD
    assert robot_rows('no_elation', _robot('no_elation', meeting=7))[0]['verdict'] == NOT_HELD
    fig7 = robot_rows('elation', _robot('elation', meeting=8))[0]
    assert fig7['claim'].startswith('Fig. 7') and fig7['verdict'] == HELD
    assert '8 of 10 seeds >= 0.6' in fig7['ours'] and fig7['seeds'] == '10 (0-9)'
    assert fig7['paper'].startswith('not given')  # the docs quote no number for Fig. 7


def test_the_switch_holds_when_the_papers_13_epochs_lie_in_our_interval():
    def switch(mean, lo, hi, switched=10):
        return robot_rows('elation', _robot('elation', switch=(mean, lo, hi, switched)))[1]
    held = switch(11.0, 6.4, 15.6)
    assert held['paper'] == 'about 13 epochs after the onset' and held['verdict'] == HELD
    assert held['ours'] == '11.0 epochs [6.4, 15.6]; 10 of 10 seeds switched'
    assert switch(5.4, 3.9, 6.9)['verdict'] == NOT_HELD
    assert switch(11.0, 6.4, 15.6, switched=5)['verdict'] == NOT_HELD  # half never switched
    assert switch(None, None, None, switched=0)['ours'].startswith('never')


def test_detected_elation_must_also_stay_off_before_the_onset():
    walk, before = robot_rows('dynamic', _robot('dynamic', elated_before=0.2))
    assert walk['verdict'] == HELD and before['verdict'] == NOT_HELD
    assert robot_rows('dynamic', _robot('dynamic', elated_before=0.05))[1]['verdict'] == HELD


def test_pools_the_paper_claims_nothing_of_have_no_verdict_row():
    assert robot_rows('elation from epoch 40', _robot('elation from epoch 40')) == []
    assert robot_rows('any_spell', _robot('any_spell')) == []


def test_fig2_rows_say_the_papers_100_percent_and_hold_by_each_groups_bound():
    def stats(mean):
        return {'mean': mean, 'ci95': [mean, mean], 'n': 2}
    claims = {'seeds': {g: [0, 1] for g in ('nine_month', 'non_walker', 'walker_with_help')},
              'time1_60cm': {'nine_month': stats(0.5), 'non_walker': stats(1.0),
                             'walker_with_help': stats(1.0)},
              'times2_3_60cm': {'nine_month': stats(0.0), 'non_walker': stats(0.25),
                                'walker_with_help': {'mean': None, 'ci95': [None, None],
                                                     'n': 0}}}
    rows = {r['claim']: r for r in infant_rows('all', claims)}
    nine = rows['Fig. 2, time 1: 9-month-olds reach for the 60 cm ball']
    assert nine['verdict'] == NOT_HELD and nine['paper'].startswith('not given')
    twelve = rows['Fig. 2, time 1: 12-month-old non-walkers reach for the 60 cm ball']
    assert twelve['paper'].startswith('1.00: all') and twelve['verdict'] == HELD
    assert rows['Fig. 2, times 2-3: 12-month-old non-walkers stop reaching for the 60 cm '
                'ball']['verdict'] == HELD
    assert rows['Fig. 2, times 2-3: walkers with help go on reaching for the 60 cm '
                'ball']['verdict'] == NOT_MEASURED
    assert len(rows) == 5  # the 9-month-olds' later times are no claim of the paper
    assert verdict_rows({'robot': {}, 'infant': {'all': claims}}) == infant_rows('all', claims)


def test_the_ratios_say_in_words_what_their_bound_means():
    said = ratio_words('ratio_12_to_9_time1', 2.5)
    assert 'at least twice as often as the 9-month-olds' in said and said.endswith(': held')
    assert ratio_words('ratio_walkers_to_non_walkers', 1.2).endswith(': not held')
    assert ratio_words('ratio_walkers_to_non_walkers', 'inf').endswith(': held')
    assert ratio_words('ratio_12_to_9_time1', None).endswith(': not measured')


def test_seeds_are_said_as_ranges():
    assert seeds_text([0, 1, 2, 3, 4]) == '0-4'
    assert seeds_text([5, 0, 1, 2, 9]) == '0-2, 5, 9'
    assert seeds_text([]) == ''
