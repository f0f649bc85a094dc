"""Bad command lines of neony_launch and neony_report: one sentence and exit code 2, at once.

Each is refused before any node process starts (the launcher's checks run in this process,
in milliseconds). The bad-input table of docs/bad-input.md names the test of each of its rows;
the last test here keeps that table honest.
"""

import ast
import os
from pathlib import Path
import re
import signal

import pytest
import rclpy
from rclpy.signals import SignalHandlerOptions

from harness import REPO
from neony_ros import launch
from neony_ros.analysis import report
from neony_ros.paths import default_params_file

ROBOT = ('--protocol', 'robot')
BAD_COMMAND_LINES = [
    (('--protocol', 'walk'), "--protocol is 'walk'; allowed: robot, infant."),
    ((*ROBOT, '--seeds', '0'), '--seeds must be at least 1, got 0.'),
    ((*ROBOT, '--epochs', '0'), '--epochs must be at least 1, got 0.'),
    ((*ROBOT, '--jobs', '0'), '--jobs must be at least 1, got 0.'),
    ((*ROBOT, '--seed0', '-1'), 'seeds -1..-1 are outside [0, 2147483647] (--seed0 and --seeds).'),
    ((*ROBOT, '--timeout', '0'), '--timeout must be a positive number of seconds, got 0.'),
    ((*ROBOT, '--params-file', '/no/such.yaml'), 'params file /no/such.yaml does not exist.'),
    ((*ROBOT, '--group', 'non_walker'),
     '--group belongs to the infant protocol (--protocol infant).'),
    (('--protocol', 'infant', '--condition', 'elation'),
     '--condition belongs to the robot protocol; the infant protocol takes --group and '
     '--epochs (its repetitions).'),
    (('--protocol', 'infant', '--onset-epoch', '2', '--trials-per-epoch', '3'),
     '--trials-per-epoch, --onset-epoch belong to the robot protocol; the infant protocol '
     'takes --group and --epochs (its repetitions).'),
    ((*ROBOT, '--condition', 'elation', '--condition', 'elation'),
     'two runs would share a folder; give each condition or group once.'),
    ((*ROBOT, '--trials', '5'),
     '--trials belongs to the quick look without --protocol; experiment runs take --seeds and '
     '--seed0.'),
    ((*ROBOT, '--seed', '3', '--nodes', 'sim_node'),
     '--seed, --nodes belong to the quick look without --protocol; experiment runs take '
     '--seeds and --seed0.'),
    ((*ROBOT, '--tau-min', '2'),
     'unknown argument(s) --tau-min 2; use --set NODE.PARAM=VALUE for node parameters.'),
    ((*ROBOT, '--set', 'tau_min=2'),
     "--set wants NODE.PARAM=VALUE (e.g. decision.tau_min=0.5), got 'tau_min=2'."),
    ((*ROBOT, '--set', 'brain.tau_min=2'),
     "--set brain.tau_min=2: 'brain' is not a node of the graph; nodes: sim, reaching, "
     'walking, affect, decision, experimenter, recorder, viewer.'),
    ((*ROBOT, '--set', 'decision.tau_min=-1'),
     "--set decision.tau_min=-1: parameter 'tau_min' is -1.0, below 0.001; allowed: a value "
     'in [0.001, 10000].'),
    ((*ROBOT, '--trials-per-epoch', '0'),
     "the experimenter would refuse trials_per_epoch=0: parameter 'trials_per_epoch' is 0, "
     'below 1; allowed: a value in [1, 10000].'),
    (('--protocol', 'infant', '--epochs', '200'),
     "the experimenter would refuse infant_repetitions=200: parameter 'infant_repetitions' is "
     '200, above 100; allowed: a value in [1, 100].'),
    (('--trials', '-1'), '--trials must be at least 1, got -1; without --trials the launcher '
                         'starts the graph and supervises it until Ctrl-C.'),
    (('--trials', '0'), '--trials must be at least 1, got 0; without --trials the launcher '
                        'starts the graph and supervises it until Ctrl-C.'),
    ((*ROBOT, '--set', 'affect.elation_mode=on'),
     '--set affect.elation_mode: the experimenter sets affect.elation_mode during every '
     'robot-protocol run from experimenter.condition and experimenter.elation_from_epoch, so '
     'this value would be overwritten; choose it with --condition, --elation-from-epoch '
     'instead.'),
    ((*ROBOT, '--set', 'walking.mature=true'),
     '--set walking.mature: the experimenter sets walking.mature during every robot-protocol '
     'run from experimenter.onset_epoch, so this value would be overwritten; choose it with '
     '--onset-epoch instead.'),
    (('--protocol', 'infant', '--sweep', 'decision.interest=0,5'),
     '--sweep decision.interest: the experimenter sets decision.interest during every '
     'infant-protocol run from experimenter.group and experimenter.infant_interest, so this '
     'value would be overwritten; choose it with --group, --set experimenter.infant_interest '
     'instead.'),
    (('--set', 'affect.elation_mode=on'),  # supervision starts the experimenter
     '--set affect.elation_mode: the experimenter sets affect.elation_mode during every '
     'robot-protocol run from experimenter.condition and experimenter.elation_from_epoch, so '
     'this value would be overwritten; choose it with --set experimenter.condition, --set '
     'experimenter.elation_from_epoch instead.'),
    ((*ROBOT, '--set', 'experimenter.condition=elation'),
     '--set experimenter.condition: experimenter.condition is set by --condition for each '
     'run; give it there, not with --set.'),
    ((*ROBOT, '--set', 'sim.seed=3'),
     '--set sim.seed: sim.seed is set by --seeds and --seed0 for each run; give it there, not '
     'with --set.'),
    (('--protocol', 'infant', '--group', 'toddler'),
     "--group 'toddler' is not a group; allowed: nine_month, non_walker, walker_with_help, "
     'walker_without_help.'),
    ((*ROBOT, '--epochs', '5', '--onset-epoch', '9'),
     '--onset-epoch 9 comes after the last epoch (--epochs 5), so it would never take effect; '
     'allowed: 0 to 5.'),
    (('--trials', '5', '--condition', 'elation'),
     '--condition belongs to experiment runs (--protocol robot or infant); the quick look '
     '(--trials) takes --seed and --nodes.'),
    (('--trials', '5', '--seed', '-2'), '--seed must be in [0, 2147483647], got -2.'),
    (('--trials', '5', '--timeout', '-1'),
     '--timeout must be a positive number of seconds, got -1.'),
]


@pytest.mark.parametrize('argv, sentence', BAD_COMMAND_LINES,
                         ids=[' '.join(a) for a, _ in BAD_COMMAND_LINES])
def test_a_bad_launcher_command_line_exits_2_with_one_sentence(launcher, tmp_path, argv,
                                                               sentence):
    code, line = launcher(*argv, '--out', tmp_path)
    assert (code, line) == (2, f'neony_launch: error: {sentence}')
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize('argv', [(*ROBOT, '--epochs', '0'), ('--trials', '0'),
                                  (*ROBOT, '--epochs', 'x')])
def test_a_bad_launcher_command_line_is_one_line_without_the_usage_block(capsys, tmp_path, argv):
    with pytest.raises(SystemExit) as info:
        launch.main([*argv, '--out', str(tmp_path)])
    err = capsys.readouterr().err
    assert info.value.code == 2
    assert len(err.splitlines()) == 1 and err.startswith('neony_launch: error: '), err
    assert 'usage:' not in err


def _mains():
    from neony_ros import bag_verbs
    from neony_ros.physics import render
    return {'neony_launch': launch.main, 'neony_report': report.main,
            'neony_bag': bag_verbs.main, 'neony_render': render.main}


@pytest.mark.parametrize('prog', ['neony_launch', 'neony_report', 'neony_bag', 'neony_render'])
def test_every_command_s_help_is_plain_text_without_docstring_markup(capsys, prog):
    with pytest.raises(SystemExit) as info:
        _mains()[prog](['--help'])
    out = capsys.readouterr().out
    assert info.value.code == 0 and out.startswith(f'usage: {prog}')
    assert not re.search(r'``|:(func|class|mod|data|meth):', out), out


@pytest.mark.parametrize('content, sentence', [
    ('decision:\n  ros__parameters:\n    - tau_min\n',
     ": the section of 'decision' must be a mapping with a 'ros__parameters' mapping of "
     'parameter names to values.'),
    ('- decision\n', ' must map node names to their sections, not be a list.'),
    ('decision: [1, 2\n', ' is not YAML at line 2.'),
])
@pytest.mark.parametrize('mode', [ROBOT, ('--trials', '2')])
def test_a_params_file_of_the_wrong_form_is_refused_and_leaves_nothing(launcher, tmp_path,
                                                                      content, sentence, mode):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(content)
    out = tmp_path / 'out'
    for _ in range(2):  # the same command again gets the same sentence: nothing was left
        code, line = launcher(*mode, '--params-file', bad, '--out', out)
        assert (code, line) == (2, f'neony_launch: error: params file {bad}{sentence}')
    assert not out.exists()


@pytest.mark.parametrize('mode', [ROBOT, ('--trials', '2')])
def test_an_out_folder_that_cannot_be_created_is_one_sentence(launcher, tmp_path, mode):
    code, line = launcher(*mode, '--out', '/proc/nope')
    assert (code, line) == (2, 'neony_launch: error: --out /proc/nope cannot be created (no '
                               'such file or directory); choose a folder where you can write.')
    nested = tmp_path / 'a' / 'b'  # checked by creating it, then removed again
    code, line = launcher(*mode, '--out', nested, '--timeout', '-1')
    assert code == 2 and 'timeout' in line and not (tmp_path / 'a').exists()


def test_a_default_onset_after_the_last_epoch_is_said_in_one_note(capsys):
    parser = launch.make_parser()
    args = parser.parse_args([*ROBOT, '--epochs', '5'])
    args.out = Path('unused')
    launch.build_specs(args, parser)
    assert capsys.readouterr().out == (
        f'neony_launch: note: the walking onset (after epoch 40, from '
        f'{default_params_file()}) comes after the last epoch (5): the robot never walks '
        'in these runs; --onset-epoch sets it.\n')


def test_a_misspelt_set_parameter_is_refused_with_the_nodes_sentence(launcher, tmp_path):
    code, line = launcher(*ROBOT, '--set', 'decision.tau_mni=2', '--out', tmp_path)
    assert code == 2
    assert line.startswith("neony_launch: error: --set decision.tau_mni=2: node 'decision' has "
                           "no parameter 'tau_mni'; its parameters are distance_bin_edges_m, ")


def test_an_existing_run_folder_is_refused_before_any_run_starts(launcher, tmp_path):
    (tmp_path / 'robot-no_elation-seed1').mkdir()
    code, line = launcher(*ROBOT, '--seeds', '2', '--out', tmp_path)
    assert (code, line) == (2, f'neony_launch: error: {tmp_path / "robot-no_elation-seed1"} '
                               'already exists; remove it, choose another --out, or pass '
                               '--force to replace it.')
    assert [p.name for p in tmp_path.iterdir()] == ['robot-no_elation-seed1']


def test_the_quick_look_refuses_an_existing_trials_folder(launcher, tmp_path):
    (tmp_path / 'trials-seed0').mkdir()
    code, line = launcher('--trials', '1', '--out', tmp_path)
    assert (code, line) == (2, f'neony_launch: error: {tmp_path / "trials-seed0"} already '
                               'exists; remove it or pass --force.')


def test_the_quick_look_refuses_a_domain_that_already_has_a_graph(capsys, tmp_path):
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    squatter = rclpy.create_node('sim', context=context)
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        code = launch.main(['--trials', '1', '--out', str(tmp_path)])
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)
        squatter.destroy_node()
        rclpy.try_shutdown(context=context)
    domain = os.environ.get('ROS_DOMAIN_ID', '0')
    assert code == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == (
        f'neony_launch: ROS_DOMAIN_ID={domain} already has a running graph (node(s) sim '
        'visible): refusing to join it; stop it or choose another ROS_DOMAIN_ID.')
    assert list(tmp_path.iterdir()) == []


def test_neony_report_refuses_a_missing_path_a_non_bag_and_an_out_that_is_a_file(
        capsys, tmp_path):
    def call(*argv):
        try:
            code = report.main([str(a) for a in argv])
        except SystemExit as exc:
            code = exc.code
        return code, capsys.readouterr().err.strip().splitlines()[-1]

    (tmp_path / 'empty').mkdir()
    (tmp_path / 'a_file').write_text('')
    assert call(tmp_path / 'missing', '--out', tmp_path / 'r') == (
        2, f'neony_report: error: {tmp_path / "missing"} does not exist.')
    assert call(tmp_path / 'empty', '--out', tmp_path / 'r') == (
        2, f'neony_report: {tmp_path / "empty"} is not a bag: it holds neither metadata.yaml '
           'nor .mcap files.')
    assert call(tmp_path / 'empty', '--out', tmp_path / 'a_file') == (
        2, f'neony_report: error: --out {tmp_path / "a_file"} is a file; give a folder for the '
           'figures and tables.')


def test_neony_report_of_a_set_folder_points_to_its_run_folders(capsys, tmp_path):
    (tmp_path / 'make-run' / 'robot-elation-seed0' / 'bag').mkdir(parents=True)
    (tmp_path / 'make-run' / 'report').mkdir()
    code = report.main([str(tmp_path / 'make-run'), '--out', str(tmp_path / 'r')])
    run = tmp_path / 'make-run' / 'robot-elation-seed0'
    assert code == 2
    assert capsys.readouterr().err == (
        f'neony_report: {tmp_path / "make-run"} is not a bag: it holds neither metadata.yaml nor '
        f'.mcap files; it is a folder of 1 run(s): give a run folder ({run}; neony_report takes '
        f'several, e.g. {tmp_path / "make-run" / "robot-*"}) or its bag ({run / "bag"}).\n')
    assert not (tmp_path / 'r').exists()


# ------------------------------------------------------------- docs/bad-input.md's table

def documented_bad_input_rows() -> list:
    """Return (bad input, sentence, test reference) for every row of docs/bad-input.md's table."""
    text = (Path(REPO) / 'docs' / 'bad-input.md').read_text()
    section = text.split('# Bad input\n', 1)[1].split('\n## ', 1)[0]
    rows = []
    for line in section.splitlines():
        cells = [c.strip() for c in re.split(r'(?<!\\)\|', line.strip())[1:-1]]
        if len(cells) == 4 and not set(cells[0]) <= set('-: ') and cells[0] != 'what':
            rows.append((cells[1], cells[2], cells[3]))
    return rows


def defined_tests(path: Path) -> set:
    """Return the names of the test functions defined in a test file."""
    tree = ast.parse(path.read_text())
    return {n.name for n in ast.walk(tree)
            if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))
            and n.name.startswith('test_')}


def test_every_test_the_bad_input_table_names_exists():
    rows = documented_bad_input_rows()
    assert len(rows) >= 40, 'the bad-input table of docs/bad-input.md is missing or short'
    for bad, sentence, refs in rows:
        names = re.findall(r'`(test/[\w/]+\.py)::(test_\w+)`', refs)
        assert names, f'row {bad!r} names no test as test/<file>.py::<test>'
        assert sentence, f'row {bad!r} gives no sentence'
        for file, name in names:
            path = Path(REPO) / file
            assert path.is_file(), f'row {bad!r}: {file} does not exist'
            assert name in defined_tests(path), f'row {bad!r}: {file} has no {name}'
