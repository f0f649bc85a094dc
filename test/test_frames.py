"""neony_ros.analysis.frames: run folders as a pandas DataFrame, one row per trial.

The runs are synthetic bags in run folders (test_report's helpers): what a user gets from
``trials(set_folder)`` is checked against the messages the bags hold.
"""

import json

import pytest
from test_report import synthetic_messages, write_run_folder

from neony_ros.analysis.frames import TRIAL_COLUMNS, trials
from neony_ros.analysis.runs import write_run_record
from neony_ros.params import UsageError

EPOCHS, TRIALS, ONSET = 4, 3, 2


def _params(condition):
    return {'experimenter': {'ros__parameters': {'epochs': EPOCHS, 'onset_epoch': ONSET,
                                                 'condition': condition}}}


@pytest.fixture(scope='module')
def study(tmp_path_factory):
    """Write a set folder of two runs: elation seed 0 and no_elation seed 1, 12 trials each."""
    out = tmp_path_factory.mktemp('study')
    for condition, seed in (('elation', 0), ('no_elation', 1)):
        folder = out / f'robot-{condition}-seed{seed}'
        write_run_folder(folder, synthetic_messages(condition, seed, EPOCHS, TRIALS, ONSET),
                         params=_params(condition))
        (folder / 'summary.json').write_text(json.dumps({'run': folder.name, 'seed': seed}))
    (out / 'report').mkdir()  # not a run: a set folder's other folders are left out
    return out


def test_a_set_folder_gives_one_row_per_trial_with_the_named_columns(study):
    df = trials(study)
    assert list(df.columns) == list(TRIAL_COLUMNS)
    assert len(df) == 2 * EPOCHS * TRIALS
    assert list(df.run.unique()) == ['robot-elation-seed0', 'robot-no_elation-seed1']
    one = df[df.run == 'robot-elation-seed0']
    assert list(one.trial) == list(range(1, EPOCHS * TRIALS + 1))  # the trial of the run
    assert list(one.trial_in_epoch[:4]) == [1, 2, 3, 1]           # the trial within the epoch
    assert list(one.epoch[:4]) == [1, 1, 1, 2]
    assert list(one.mature) == [e > ONSET for e in one.epoch]
    assert set(df.outcome) <= {'success', 'failure', 'none'}
    assert set(df.condition) == {'elation', 'no_elation'} and set(df.seed) == {0, 1}


def test_the_rows_are_the_bag_s_trials_and_the_same_from_run_json(study):
    folder = study / 'robot-elation-seed0'
    from_bag = trials(folder)
    msgs = synthetic_messages('elation', 0, EPOCHS, TRIALS, ONSET)
    assert list(from_bag.choice) == [m.data for t, m in msgs if t == '/decision/choice']
    codes = {1: 'success', -1: 'failure', 0: 'none'}
    assert list(from_bag.outcome) == [codes[m.data[1]] for t, m in msgs
                                      if t == '/decision/outcome']
    write_run_record(folder)  # what the report reads instead of the bag
    record = json.loads((folder / 'run.json').read_text())['data']
    assert list(record['trial_tags']) == ['epoch', 'trial_in_epoch']  # named columns
    assert list(record['outcomes']) == ['trial', 'outcome']
    assert trials(folder).equals(from_bag)  # deterministic, whichever it was read from


def test_a_mature_epoch_groupby_gives_the_choice_shares(study):
    df = trials(study)
    shares = df[df.mature].groupby('condition').choice.value_counts(normalize=True)
    assert shares['elation', 'walk'] == 1.0 and shares['no_elation', 'walk'] == 1.0


def test_a_path_that_holds_no_run_is_one_sentence(tmp_path):
    (tmp_path / 'empty').mkdir()
    with pytest.raises(UsageError) as info:
        trials(tmp_path / 'empty')
    assert str(info.value) == (f'{tmp_path / "empty"} holds no run: give run folders (with '
                               'bag/), bag folders or a folder of run folders (neony_launch '
                               '--out).')
    with pytest.raises(UsageError, match='does not exist'):
        trials(tmp_path / 'missing')
