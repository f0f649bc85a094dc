"""Run folders as pandas DataFrames: one row per trial, named columns.

``pip install '.[analysis]'`` installs pandas (``make`` installs it with the suite's tools)::

    from neony_ros.analysis.frames import trials
    df = trials('runs/make-run')                  # a set folder, run folders or bag folders
    df[df.mature].groupby(['condition', 'epoch']).choice.value_counts(normalize=True)

Each run is read as ``neony_report`` reads it (:func:`neony_ros.analysis.runs.read_run`: its
``run.json`` when that was written from the bag the folder holds, else the bag). ``trial`` is
the trial of the run (1, 2, ...; what ``/decision/outcome`` and ``/affect/state`` count);
``trial_in_epoch`` is the experimenter's count within the epoch (``/experiment/trial``).
"""

from pathlib import Path
from typing import List, Sequence, Union

from neony_ros.analysis.runs import decided_elated, read_run, Run, RUN_RECORD
from neony_ros.bag.errors import BagError
from neony_ros.names import OUTCOME_FAILURE, OUTCOME_NONE, OUTCOME_SUCCESS
from neony_ros.params import UsageError

#: The columns of :func:`trials`, in order, and what each holds.
TRIAL_COLUMNS = {
    'run': "the run's folder name (robot-elation-seed0)",
    'protocol': 'robot or infant',
    'condition': 'the robot condition (no_elation, elation, dynamic, any_spell)',
    'group': 'the infant group (nine_month, ...); None in the robot protocol',
    'seed': "the run's seed",
    'grid': "the run's --sweep grid point (tau_min=0.5,tau_gain=10); '' without a sweep",
    'trial': 'the trial of the run, 1, 2, ... (/decision/outcome, /affect/state)',
    'epoch': 'the epoch (robot: 1..epochs; infant: 0 = prior, 1.. = time)',
    'trial_in_epoch': 'the trial within its epoch, 1.. (/experiment/trial)',
    'mature': 'robot: after the walking onset (epoch > onset_epoch); infant: False',
    'choice': 'reach, walk or none',
    'outcome': 'success, failure or none (no response)',
    'state': "the decision node's distance state (None in bags before 2026-12-23)",
    'frustration': 'frustration after the trial',
    'elated': 'elated after the trial',
    'decided_elated': 'elated when the choice was made and learned (after the trial before)',
}
OUTCOME_NAMES = {OUTCOME_SUCCESS: 'success', OUTCOME_FAILURE: 'failure', OUTCOME_NONE: 'none'}


def run_folders(paths: Sequence[Union[str, Path]]) -> List[Path]:
    """Return the run (or bag) folders of ``paths``, a set folder's runs in name order.

    A folder with ``bag/``, ``run.json`` or a bag's ``metadata.yaml`` / ``.mcap`` files is one
    run; any other folder is a set folder, whose sub-folders that are runs are taken. A path
    that is neither is a UsageError (one sentence).
    """
    found = []
    for path in map(Path, paths):
        if not path.exists():
            raise UsageError(f'{path} does not exist; give run folders (with bag/), bag folders '
                             'or a folder of run folders (neony_launch --out).')
        if _is_run(path):
            found.append(path)
            continue
        runs = sorted(p for p in path.iterdir() if p.is_dir() and _is_run(p)) \
            if path.is_dir() else []
        if not runs:
            raise UsageError(f'{path} holds no run: give run folders (with bag/), bag folders '
                             'or a folder of run folders (neony_launch --out).')
        found.extend(runs)
    return found


def _is_run(path: Path) -> bool:
    return path.is_dir() and ((path / 'bag').is_dir() or (path / RUN_RECORD).is_file()
                              or (path / 'metadata.yaml').is_file()
                              or any(path.glob('*.mcap')))


def trial_rows(run: Run) -> List[dict]:
    """Return one row (:data:`TRIAL_COLUMNS`) per decided trial of a run (plain Python)."""
    data = run.data
    outcomes, frustration, elated = data.trial_outcomes(), data.frustration(), data.elated()
    when_decided = decided_elated(run)
    infant = run.protocol == 'infant'
    rows = []
    for k in range(data.n_trials):
        tag = data.trial_tags[k] if k < len(data.trial_tags) else [None, None]
        epoch = tag[0]
        rows.append({
            'run': data.name, 'protocol': run.protocol,
            'condition': None if infant else run.condition,
            'group': run.experimenter('group', run.condition) if infant else None,
            'seed': run.seed, 'grid': run.grid_label, 'trial': k + 1, 'epoch': epoch,
            'trial_in_epoch': tag[1],
            'mature': False if infant or epoch is None else epoch > run.onset_epoch,
            'choice': data.choices[k], 'outcome': OUTCOME_NAMES[int(outcomes[k])],
            'state': data.states.get(k + 1), 'frustration': float(frustration[k]),
            'elated': bool(elated[k]), 'decided_elated': bool(when_decided[k]),
        })
    return rows


def trials(*paths: Union[str, Path]):
    """Return a pandas DataFrame of every trial of the runs in ``paths``, one row per trial.

    ``paths``: run folders (``OUT/robot-elation-seed0``), bag folders, or set folders (the
    ``--out`` of ``neony_launch``, whose run folders are all read), given one by one or as a
    list. Columns:
    :data:`TRIAL_COLUMNS`, in that order; rows in run order, then trial order. A path that
    holds no run, or a bag that cannot be read, is a UsageError (one sentence).
    """
    import pandas as pd

    given = [p for item in paths for p in
             (item if isinstance(item, (list, tuple)) else [item])]  # trials(a, b) or ([a, b])
    rows = []
    for folder in run_folders(given):
        try:
            rows.extend(trial_rows(read_run(folder)))
        except BagError as exc:
            raise UsageError(str(exc)) from None
    return pd.DataFrame(rows, columns=list(TRIAL_COLUMNS))
