"""neony_report's figure logic on synthetic runs: the shares, bands and tables a reader sees."""

import json
from types import SimpleNamespace as Msg

import numpy as np
import pytest

from neony_ros.analysis.report import main as report_main, summary_rows, write_figures
from neony_ros.analysis.runs import (
    after_onset_shares,
    group_runs,
    infant_reach_rates,
    Run,
    RunData,
)
from neony_ros.analysis.stats import mean_band
from neony_ros.names import OPTIONS


def _dims(*sizes):
    return Msg(dim=[Msg(size=s, label=f'd{i}') for i, s in enumerate(sizes)])


CLOSE_STATE, FAR_STATE = 1, 5  # 0.17 m and 0.40 m at the default decision bins


def q_far_walk(trial, walk_after):
    """Q(far, walk) after ``trial`` of a synthetic run: rising where it walks, falling not."""
    return 0.5 * trial if walk_after else -0.5 * trial


def synthetic_run(condition, seed, epochs=6, trials=4, onset=3, walk_after=True,
                  shuffle_topics=False, protocol='robot'):
    """Build a run's messages as a bag holds them; after onset the choice follows walk_after."""
    data = RunData(name=f'{protocol}-{condition}-seed{seed}', seed=seed)
    msgs = synthetic_messages(condition, seed, epochs, trials, onset, walk_after, protocol)
    if shuffle_topics:  # a bag interleaves topics by log time: only each topic's order holds
        by_topic = {}
        for topic, m in msgs:
            by_topic.setdefault(topic, []).append(m)
        msgs = [(topic, m) for topic, ms in reversed(list(by_topic.items())) for m in ms]
    for topic, m in msgs:
        data.add(topic, m, 0)
    params = {'experimenter': {'ros__parameters': {'epochs': epochs, 'onset_epoch': onset,
                                                   'condition': condition}}}
    return Run(data, protocol, condition, seed, params)


def synthetic_messages(condition, seed, epochs=6, trials=4, onset=3, walk_after=True,
                       protocol='robot'):
    """Return a run's ``(topic, message)`` list in publication order (see synthetic_run)."""
    rng = np.random.default_rng(seed)
    msgs = [('/experiment/protocol', Msg(data=protocol)),
            ('/experiment/condition', Msg(data=condition))]
    k = 0
    for e in range(1, epochs + 1):
        msgs.append(('/experiment/epoch', Msg(data=e)))
        for t in range(1, trials + 1):
            k += 1
            if e > onset:
                choice = 'walk' if walk_after else 'none'
            else:
                choice = OPTIONS[rng.integers(3)]
            outcome = 0 if choice == 'none' else (1 if e > onset + 1 else -1)
            state = FAR_STATE if e > onset or t % 2 else CLOSE_STATE  # mature: only far
            msgs.append(('/experiment/trial', Msg(data=[e, t])))
            msgs.append(('/decision/outcome', Msg(data=[k, outcome, 0, state])))
            msgs.append(('/decision/choice', Msg(data=choice)))
            msgs.append(('/affect/state', Msg(data=[k, 0.5 if outcome < 0 else 0.1,
                                                    float(condition == 'elation'), 0.8])))
            q = np.arange(18.0).reshape(6, 3) + seed
            q[FAR_STATE, 1] = q_far_walk(k, walk_after)
            msgs.append(('/decision/q_values', Msg(data=list(q.ravel()), layout=_dims(6, 3))))
    msgs.append(('/experiment/done', Msg(data=True)))
    return msgs


def test_choice_shares_per_epoch_follow_each_topics_own_order_not_the_interleaving():
    plain = synthetic_run('elation', 1)
    shuffled = synthetic_run('elation', 1, shuffle_topics=True)
    assert np.array_equal(plain.data.choice_shares(6), shuffled.data.choice_shares(6))
    shares = plain.data.choice_shares(6)
    assert np.allclose(shares.sum(axis=1), 1.0)
    assert np.allclose(shares[3:], [[0, 1, 0]] * 3)  # walk only after onset


def test_after_onset_shares_separate_the_conditions():
    assert after_onset_shares(synthetic_run('elation', 0))['walk'] == 1.0
    assert after_onset_shares(synthetic_run('no_elation', 0, walk_after=False))['none'] == 1.0


def test_walking_success_is_the_share_of_walk_trials_that_succeeded():
    run = synthetic_run('elation', 2)
    rate = run.data.walking_success(6)
    assert rate[3] == 0.0 and rate[4] == 1.0 and rate[5] == 1.0


def test_mean_band_is_a_t_interval_and_collapses_for_one_seed():
    mean, lo, hi, n = mean_band([np.array([0.0]), np.array([1.0]), np.array([2.0])])
    assert mean[0] == 1.0 and n[0] == 3
    assert hi[0] - mean[0] == pytest.approx(4.303 * 1.0 / np.sqrt(3))
    mean, lo, hi, n = mean_band([np.array([0.4])])
    assert lo[0] == hi[0] == 0.4


def test_mean_band_ignores_epochs_a_seed_did_not_have():
    mean, lo, hi, n = mean_band([np.array([1.0, np.nan]), np.array([0.0, 0.5])])
    assert mean[1] == 0.5 and n[1] == 1 and lo[1] == hi[1] == 0.5


def test_runs_pool_by_condition_and_elation_start():
    late = synthetic_run('elation', 0)
    late.params['experimenter']['ros__parameters']['elation_from_epoch'] = 40
    groups = group_runs([synthetic_run('elation', 0), synthetic_run('elation', 1), late,
                         synthetic_run('no_elation', 0)])
    assert {k: len(v) for k, v in groups.items()} == {
        'elation': 2, 'elation from epoch 40': 1, 'no_elation': 1}


def test_infant_reach_rates_per_distance_and_time_come_from_the_experimenter():
    data = RunData(name='infant')
    rates = [[100.0, 100.0], [50.0, float('nan')]]  # 30 cm: time 1, 2; 60 cm: time 1 only
    data.add('/experiment/reach_rates', Msg(data=[v for row in rates for v in row], layout=Msg(
        dim=[Msg(size=2, label='distance_cm:30,60'), Msg(size=2, label='time:1,2')])))
    run = Run(data, 'infant', 'non_walker', 0, {})
    assert infant_reach_rates(run) == {(30, 1): 1.0, (30, 2): 1.0, (60, 1): 0.5}


def test_the_report_writes_every_figure_and_a_row_per_run(tmp_path):
    runs = [synthetic_run('no_elation', s, walk_after=False) for s in range(3)] + \
        [synthetic_run('elation', s) for s in range(3)]
    written = write_figures(runs, tmp_path)
    names = {p.name for p in written}
    assert {'choices_no_elation.png', 'choices_elation.png', 'conditions.png', 'affect.png',
            'walking_success.png', 'q_values.png', 'summary.csv', 'summary.json'} <= names
    for path in written:
        assert path.stat().st_size > 0
    rows = summary_rows(runs)
    assert [r['after_onset_none'] for r in rows[:3]] == [1.0, 1.0, 1.0]
    assert [r['after_onset_walk'] for r in rows[3:]] == [1.0, 1.0, 1.0]
    import json
    groups = json.loads((tmp_path / 'summary.json').read_text())['groups']
    assert groups['elation']['after_onset_walk']['mean'] == 1.0
    assert groups['no_elation']['seeds'] == 3
    assert len((tmp_path / 'summary.csv').read_text().splitlines()) == 1 + len(runs)


def test_an_infant_row_says_how_many_test_presentations_were_decided_elated():
    elated = synthetic_run('elation', 0, epochs=3, onset=0, protocol='infant')
    plain = synthetic_run('no_elation', 1, epochs=3, onset=0, protocol='infant')
    rows = {r['run']: r for r in summary_rows([elated, plain])}
    elated_row, plain_row = rows['infant-elation-seed0'], rows['infant-no_elation-seed1']
    # the first presentation follows no elated update; every later one does
    assert elated_row['elated_at_presentations'] == pytest.approx(11 / 12, abs=1e-4)
    assert plain_row['elated_at_presentations'] == 0.0
    # The trials before the test (prior presentations, or a life with history 'life').
    assert elated_row['history_trials'] == int(np.sum(elated.data.trial_epochs() == 0))
    assert 'walks_after_onset' not in elated_row  # robot-only columns stay robot's


def test_an_infant_row_shows_its_group_and_trials_not_a_robot_condition_or_epochs():
    from test_paper_figures import infant_run
    robot, infant = summary_rows([synthetic_run('no_elation', 0), infant_run('walker_with_help',
                                                                              [100, 100, 0])])
    assert infant['group'] == 'infant walker_with_help' and infant['trials'] == 1
    assert 'condition' not in infant and 'epochs' not in infant
    assert not any(key.startswith(('before_onset', 'after_onset')) for key in infant)
    assert robot['condition'] == 'no_elation' and robot['epochs'] == 6


def test_parameters_csv_has_every_node_parameter_with_the_files_value_or_the_code_default(
        tmp_path):
    import csv

    from neony_ros.config.registry import node_parameters
    from neony_ros.model.affect import AffectConfig

    run = synthetic_run('no_elation', 0)
    run.params['decision'] = {'ros__parameters': {'learning_rate': 0.25}}
    write_figures([run], tmp_path)
    with open(tmp_path / 'parameters.csv') as stream:
        rows = list(csv.DictReader(stream))
    columns = [f'{node}.{name}' for node, table in node_parameters().items() for name in table]
    assert list(rows[0]) == ['run', 'finished', *columns]
    assert rows[0]['decision.learning_rate'] == '0.25'              # the run's file
    assert rows[0]['affect.spell_trials'] == str(AffectConfig().spell_trials)  # the default
    assert rows[0]['experimenter.onset_epoch'] == '3'


def test_a_run_reports_the_default_of_a_parameter_its_file_leaves_out():
    from neony_ros.model.decision import DecisionConfig
    run = synthetic_run('no_elation', 0)
    assert run.param('decision', 'learning_rate') == DecisionConfig().learning_rate
    with pytest.raises(KeyError):
        run.param('decision', 'no_such_parameter')


# ------------------------------------ neony_report on bags: refused or reported, no traceback

# The type of each topic synthetic_messages publishes, as the recorder writes them.
_TYPES = {'/experiment/protocol': 'String', '/experiment/condition': 'String',
          '/experiment/epoch': 'Int32', '/experiment/trial': 'Int32MultiArray',
          '/experiment/done': 'Bool', '/decision/choice': 'String',
          '/decision/outcome': 'Int32MultiArray', '/affect/state': 'Float64MultiArray',
          '/decision/q_values': 'Float64MultiArray'}


def write_run_folder(folder, msgs, params=None, chunk_size=None):
    """Write ``msgs`` (``(topic, Msg)``) as a run folder's ``bag/``; every topic is declared."""
    from rclpy.serialization import serialize_message
    import std_msgs.msg as std
    import yaml

    from neony_ros.bag import BagWriter, QosRecord

    kwargs = {'chunk_size': chunk_size} if chunk_size else {}
    with BagWriter(folder / 'bag', **kwargs) as writer:
        for topic, kind in _TYPES.items():
            writer.add_topic(topic, f'std_msgs/msg/{kind}', [QosRecord(depth=1000)])
        for t, (topic, m) in enumerate(msgs):
            msg = getattr(std, _TYPES[topic])()
            msg.data = m.data
            if hasattr(m, 'layout'):
                msg.layout.dim = [std.MultiArrayDimension(label=d.label, size=d.size)
                                  for d in m.layout.dim]
            writer.write(topic, serialize_message(msg), 1_000_000 * (t + 1))
    if params is not None:
        (folder / 'params.yaml').write_text(yaml.safe_dump(params))
    return folder


def quick_look_messages(n=10):
    """Return a quick look's trials (neony_launch --trials): decisions, no experimenter message."""
    return [(topic, m) for topic, m in synthetic_messages('elation', 0, epochs=1, trials=n)
            if not topic.startswith('/experiment/')]


def report_cli(capsys, *argv):
    """Call ``neony_report`` in this process; return (exit code, stdout lines, stderr lines)."""
    try:
        code = report_main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out.splitlines(), err.splitlines()


def no_experiment(path, several=False):
    """Return the sentence neony_report refuses a run folder without an experiment with."""
    holds, bags = ('hold', 'their bags have') if several else ('holds', 'its bag has')
    return (f'neony_report: {path} {holds} no experiment: {bags} no /experiment/protocol or '
            '/experiment/trial message, as a quick look (neony_launch --trials N) records, so '
            'there is nothing to report; run an experiment (neony_launch --protocol robot '
            '--condition elation --out DIR, or --protocol infant) and report its run folders'
            f'{", or leave these out" if several else ""}.')


def test_a_quick_looks_bag_without_an_experiment_is_refused_in_one_sentence(capsys, tmp_path):
    quick = write_run_folder(tmp_path / 'quick', quick_look_messages())
    code, out, err = report_cli(capsys, quick, '--out', tmp_path / 'r')
    assert (code, out, err) == (2, [], [no_experiment(quick)])
    assert not (tmp_path / 'r').exists()
    code, out, err = report_cli(capsys, quick / 'bag', '--out', tmp_path / 'r')  # the bag alone
    assert (code, err) == (2, [no_experiment(quick / 'bag')]) and not (tmp_path / 'r').exists()


def test_runs_of_which_some_lack_an_experiment_are_all_refused_naming_those(capsys, tmp_path):
    good = write_run_folder(tmp_path / 'robot-elation-seed0', synthetic_messages('elation', 0))
    quick = [write_run_folder(tmp_path / f'quick{k}', quick_look_messages()) for k in (1, 2)]
    code, out, err = report_cli(capsys, good, *quick, '--out', tmp_path / 'r')
    assert (code, out) == (2, [])
    assert err == [no_experiment(f'{quick[0]}, {quick[1]}', several=True)]
    assert not (tmp_path / 'r').exists()


def test_a_refused_report_leaves_no_output_folder_behind(capsys, tmp_path):
    good = write_run_folder(tmp_path / 'robot-elation-seed0', synthetic_messages('elation', 0))
    (tmp_path / 'empty').mkdir()
    damaged = tmp_path / 'damaged' / 'bag'
    damaged.mkdir(parents=True)
    (damaged / 'bag_0.mcap').write_bytes(b'not an mcap file at all')
    for bad, said in ((tmp_path / 'empty', f'{tmp_path / "empty"} is not a bag: it holds '
                       'neither metadata.yaml nor .mcap files.'),
                      (damaged.parent, f'{damaged / "bag_0.mcap"} is not an MCAP file (it does '
                       'not start with the MCAP magic).')):
        code, out, err = report_cli(capsys, good, bad, '--out', tmp_path / 'r0')
        assert (code, out, err) == (2, [], [f'neony_report: {said}'])
        assert not (tmp_path / 'r0').exists()
    (tmp_path / 'mine').mkdir()  # an --out the user made stays, empty
    assert report_cli(capsys, tmp_path / 'empty', '--out', tmp_path / 'mine')[0] == 2
    assert (tmp_path / 'mine').is_dir() and not any((tmp_path / 'mine').iterdir())


def test_mean_band_of_no_runs_or_runs_of_no_epochs_is_empty_not_an_error():
    for rows, shape in (([], (0,)), ([np.zeros((0, 3))], (0, 3)),
                        ([np.zeros((0, 3))] * 3, (0, 3))):
        mean, lo, hi, n = mean_band(rows)
        assert mean.shape == lo.shape == hi.shape == n.shape == shape


def test_an_experiment_cut_short_before_its_onset_is_reported_not_a_traceback(capsys, tmp_path):
    # a bag alone (no params.yaml: the onset is the default, epoch 40) that stopped in epoch 1
    cut = [(t, m) for t, m in synthetic_messages('elation', 0, epochs=1, trials=3)
           if t != '/experiment/done']
    bag = write_run_folder(tmp_path / 'cut', cut)
    code, out, err = report_cli(capsys, bag, '--out', tmp_path / 'r')
    assert code == 0 and err == []
    assert out[-1] == f'neony_report: wrote {tmp_path / "r" / "index.html"}'
    assert json.loads((tmp_path / 'r' / 'summary.json').read_text())['runs'][0]['trials'] == 3


@pytest.mark.parametrize('keep', [0.97, 0.6, 0.3, 0.02])
def test_a_truncated_bag_gives_a_report_or_one_sentence_never_a_traceback(capsys, tmp_path, keep):
    folder = write_run_folder(tmp_path / 'robot-elation-seed0',
                              synthetic_messages('elation', 0, epochs=8, trials=6),
                              params={'experimenter': {'ros__parameters': {
                                  'epochs': 8, 'onset_epoch': 4, 'condition': 'elation'}}},
                              chunk_size=2000)
    mcap = folder / 'bag' / 'bag_0.mcap'
    data = mcap.read_bytes()
    mcap.write_bytes(data[:int(len(data) * keep)])  # the recorder was killed
    (folder / 'bag' / 'metadata.yaml').unlink()      # before it wrote metadata.yaml
    code, out, err = report_cli(capsys, folder, '--out', tmp_path / 'r')
    if code == 0:
        assert out[-1] == f'neony_report: wrote {tmp_path / "r" / "index.html"}'
        assert err == [] and any('the bag is unfinished' in line for line in out)
    else:
        assert code == 2 and out == [] and len(err) == 1 and err[0].startswith('neony_report: ')
        assert not (tmp_path / 'r').exists()


@pytest.fixture
def drawn(monkeypatch):
    """Return a function that draws one report figure and returns it still open."""
    from neony_ros.analysis.plots import pyplot
    plt = pyplot()
    close, figures = plt.close, []
    monkeypatch.setattr(plt, 'close', lambda fig=None: figures.append(fig))

    def draw(plot, *args):
        plot(*args)
        return figures[-1]
    yield draw
    for fig in figures:
        close(fig)


def _forced_pools(epochs=6):
    runs = [synthetic_run('no_elation', s, epochs=epochs, walk_after=False) for s in range(3)]
    runs += [synthetic_run('dynamic', s, epochs=epochs, walk_after=False) for s in range(3)]
    runs += [synthetic_run('elation', s, epochs=epochs) for s in range(3)]
    return group_runs(runs)


def _band_ys(ax):
    return np.concatenate([p.vertices[:, 1] for c in ax.collections for p in c.get_paths()])


def test_in_affect_png_every_pool_has_a_line_of_its_own_and_bands_stay_within_bounds(drawn,
                                                                                      tmp_path):
    from neony_ros.analysis.report import plot_affect
    fig = drawn(plot_affect, _forced_pools(), tmp_path / 'affect.png')
    frustration, elated, per_epoch = fig.axes
    for ax in fig.axes:
        lines = [line for line in ax.get_lines() if line.get_label() in
                 ('no_elation', 'dynamic', 'elation')]
        styles = {(line.get_linestyle(), line.get_marker()) for line in lines}
        assert len(lines) == 3 and len(styles) == 3  # no_elation and dynamic coincide here
    assert np.nanmin(_band_ys(frustration)) >= 0.0  # a t-band of frustration can go below 0
    assert 0.0 <= np.nanmin(_band_ys(per_epoch)) and np.nanmax(_band_ys(per_epoch)) <= 100.0


def test_every_percentage_axis_of_the_report_is_percent_of_trials_from_0_to_100(drawn,
                                                                                tmp_path):
    from neony_ros.analysis.paper import plot_after_onset
    from neony_ros.analysis.report import plot_choices
    pools = _forced_pools()
    for fig in (drawn(plot_choices, pools['elation'], 'elation', tmp_path / 'c.png'),
                drawn(plot_after_onset, pools, tmp_path / 'a.png')):
        ax = fig.axes[0]
        assert ax.get_ylabel() == '% of trials'
        assert ax.get_ylim()[0] <= 0 and 100 <= ax.get_ylim()[1] <= 110
        assert 0.0 <= np.nanmin(_band_ys(ax)) and np.nanmax(_band_ys(ax)) <= 100.0


def test_q_values_png_labels_the_visited_states_by_distance_and_leaves_out_the_others(drawn,
                                                                                      tmp_path):
    from neony_ros.analysis.report import plot_q_values
    fig = drawn(plot_q_values, _forced_pools(), tmp_path / 'q.png')
    for ax in fig.axes:
        assert [t.get_text() for t in ax.get_xticklabels()] == ['16-20 cm', '>= 32 cm']


def test_q_far_walk_png_draws_each_pools_q_far_walk_over_the_trials(drawn, tmp_path):
    from neony_ros.analysis.report import plot_q_far_walk
    fig = drawn(plot_q_far_walk, _forced_pools(), tmp_path / 'q_far_walk.png')
    ax = fig.axes[0]
    lines = {line.get_label().split(' (')[0]: line for line in ax.get_lines()
             if '(3 seeds)' in line.get_label()}
    assert set(lines) == {'no_elation', 'dynamic', 'elation'}
    n = 6 * 4
    for name, line in lines.items():
        x, y = line.get_data()
        assert list(x) == list(range(1, n + 1))
        assert y[-1] == q_far_walk(n, walk_after=name == 'elation')
    assert '>= 32 cm' in ax.get_title()


def test_without_decision_states_in_the_bags_no_q_far_walk_figure_is_written(tmp_path):
    from neony_ros.analysis.report import plot_q_far_walk
    run = synthetic_run('elation', 0)
    run.data.states.clear()  # bags before 2026-12-23 carry no state
    assert plot_q_far_walk({'elation': [run]}, tmp_path / 'q.png') is None
    assert not (tmp_path / 'q.png').exists()
