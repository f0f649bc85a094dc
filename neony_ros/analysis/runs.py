"""A run's trials rebuilt from its messages: :class:`RunData` (pure: numpy, no rclpy).

The launcher feeds it live messages while a run goes on, the report the messages of a
finished run's bag; :mod:`neony_ros.analysis.report` turns it into figures and tables.
"""

import json
import math
from pathlib import Path
from typing import Dict, Iterable, List, Optional

import numpy as np

from neony_ros import names
from neony_ros.analysis.stats import mean_band, rounded
from neony_ros.bag.metadata import load_yaml
from neony_ros.config.files import given
from neony_ros.config.registry import parameter_default
from neony_ros.names import (
    DEFAULT_ONSET_EPOCH,
    OPTIONS,
    OUTCOME_FAILURE,
    OUTCOME_NONE,
    OUTCOME_SUCCESS,
)

# Where each value sits in its array message.
_TRIAL_EPOCH = names.EXPERIMENT_TRIAL_FIELDS.index('epoch')
_OUTCOME_TRIAL = names.OUTCOME_FIELDS.index('trial')
_OUTCOME_CODE = names.OUTCOME_FIELDS.index('outcome')
_OUTCOME_STATE = names.OUTCOME_FIELDS.index('state')
_AFFECT_TRIAL = names.AFFECT_STATE_FIELDS.index('trial')
_AFFECT_FRUSTRATION = names.AFFECT_STATE_FIELDS.index('frustration')
_AFFECT_ELATION = names.AFFECT_STATE_FIELDS.index('elation')

def _nan_none(array: np.ndarray) -> list:
    """Return a 2-D float array as nested lists, NaN as None (JSON has no NaN)."""
    return [[None if math.isnan(v) else float(v) for v in row] for row in array.tolist()]


class RunData:
    """One run's trials, rebuilt from its messages in the order each topic was published.

    Topics are matched by their own indices, never by arrival order across topics (a bag
    orders messages by log time, and many share one sim-time instant): the k-th
    ``/decision/choice`` is the choice of the trial ``[k, outcome]`` on ``/decision/outcome``
    (the decision node publishes both per trial, in that order), ``/affect/state`` carries the
    trial it follows, and the k-th ``/experiment/trial`` is the k-th trial the experimenter ran.
    """

    def __init__(self, name: str = '', seed: Optional[int] = None):
        self.name, self.seed = name, seed
        self.protocol: Optional[str] = None
        self.condition: Optional[str] = None
        self.epoch = 0
        self.epochs_started: List[int] = []
        self.trial_tags: List[list] = []   # /experiment/trial data: [epoch, trial_in_epoch]
        self.choices: List[str] = []
        self.outcomes: Dict[int, int] = {}
        self.affect: Dict[int, tuple] = {}  # trial -> (frustration, elated)
        self.states: Dict[int, int] = {}  # trial -> decision state (bags before 2026-12-23: none)
        self.q_history: List[np.ndarray] = []  # every /decision/q_values, in order
        self.q_labels: List[str] = []
        self.reach_rates: Optional[np.ndarray] = None  # infant: percent, distance x time
        self.reach_distances_cm: List[int] = []
        self.done_value: Optional[bool] = None  # /experiment/done: True done, False aborted
        self.end_ns = 0

    def add(self, topic: str, msg, t_ns: int = 0) -> None:
        """Take one message of a run (any topic; those not used are ignored)."""
        self.end_ns = max(self.end_ns, int(t_ns))
        if topic == names.EXPERIMENT_PROTOCOL:
            self.protocol = msg.data
        elif topic == names.EXPERIMENT_CONDITION:
            self.condition = msg.data
        elif topic == names.EXPERIMENT_EPOCH:
            self.epoch = int(msg.data)
            self.epochs_started.append(self.epoch)
        elif topic == names.EXPERIMENT_TRIAL:
            self.trial_tags.append([int(v) for v in msg.data])
            self.epoch = max(self.epoch, int(msg.data[_TRIAL_EPOCH]))
        elif topic == names.EXPERIMENT_DONE:
            self.done_value = bool(msg.data)
        elif topic == names.CHOICE:
            self.choices.append(msg.data)
        elif topic == names.OUTCOME:
            self.outcomes[int(msg.data[_OUTCOME_TRIAL])] = int(msg.data[_OUTCOME_CODE])
            if len(msg.data) > _OUTCOME_STATE:
                self.states[int(msg.data[_OUTCOME_TRIAL])] = int(msg.data[_OUTCOME_STATE])
        elif topic == names.AFFECT_STATE:
            self.affect[int(msg.data[_AFFECT_TRIAL])] = (float(msg.data[_AFFECT_FRUSTRATION]),
                                                   bool(msg.data[_AFFECT_ELATION]))
        elif topic == names.Q_VALUES:
            dims = [d.size for d in msg.layout.dim] or [len(msg.data)]
            self.q_history.append(np.asarray(msg.data, dtype=float).reshape(dims))
            if len(msg.layout.dim) > 1:
                self.q_labels = [d.label for d in msg.layout.dim]
        elif topic == names.EXPERIMENT_REACH_RATES:
            dims = [d.size for d in msg.layout.dim]
            self.reach_rates = np.asarray(msg.data, dtype=float).reshape(dims)
            label = msg.layout.dim[0].label if msg.layout.dim else ''
            if ':' in label:
                self.reach_distances_cm = [int(v) for v in label.split(':', 1)[1].split(',')]

    @property
    def done(self) -> bool:
        """Whether the experimenter said the run is complete."""
        return self.done_value is True

    def consistent(self) -> bool:
        """Whether every topic has caught up: protocol seen, each tagged trial decided."""
        n = len(self.trial_tags)
        return (self.protocol is not None and self.condition is not None
                and len(self.choices) == n and len(self.outcomes) == n
                and (n == 0 or n in self.affect))

    # -- the trials ---------------------------------------------------------------------------

    @property
    def n_trials(self) -> int:
        """Trials with a choice (the decision node answered)."""
        return len(self.choices)

    def trial_epochs(self) -> np.ndarray:
        """Return the epoch of each decided trial (from the experimenter's tags, in order)."""
        n = min(self.n_trials, len(self.trial_tags))
        return np.array([self.trial_tags[k][0] for k in range(n)], dtype=int)

    def trial_outcomes(self) -> np.ndarray:
        """Outcome of trial 1..n (-1 failure, 0 none, 1 success); a missing one is 0."""
        return np.array([self.outcomes.get(k + 1, 0) for k in range(self.n_trials)], dtype=int)

    def frustration(self) -> np.ndarray:
        """Frustration after each trial (NaN where the affect update was not seen)."""
        return np.array([self.affect.get(k + 1, (math.nan, False))[0]
                         for k in range(self.n_trials)])

    def elated(self) -> np.ndarray:
        """Whether the robot was elated after each trial."""
        return np.array([self.affect.get(k + 1, (0.0, False))[1] for k in range(self.n_trials)],
                        dtype=float)

    @property
    def q_values(self) -> Optional[np.ndarray]:
        """The last Q-values published (None: none recorded)."""
        return self.q_history[-1] if self.q_history else None

    def q_after(self, trial: int) -> Optional[np.ndarray]:
        """Q-values after trial ``trial`` (0: before the first), None if not recorded.

        The decision node publishes its Q once at start and once after every trial; the bag may
        lack the first, so the messages are counted from the last (after trial n).
        """
        k = len(self.q_history) - 1 - (self.n_trials - trial)
        return self.q_history[k] if 0 <= k < len(self.q_history) else None

    def choice_shares(self, epochs: int) -> np.ndarray:
        """[epochs, 3] share of reach, walk, none among each epoch's trials (NaN: no trial)."""
        shares = np.full((epochs, len(OPTIONS)), math.nan)
        tags = self.trial_epochs()
        for e in range(1, epochs + 1):
            picked = [self.choices[k] for k in np.flatnonzero(tags == e)]
            if picked:
                shares[e - 1] = [picked.count(o) / len(picked) for o in OPTIONS]
        return shares

    def walking_success(self, epochs: int) -> np.ndarray:
        """Per epoch: the share of walk trials that succeeded (NaN: no walk that epoch)."""
        rate = np.full(epochs, math.nan)
        tags, outcomes = self.trial_epochs(), self.trial_outcomes()
        for e in range(1, epochs + 1):
            walks = [k for k in np.flatnonzero(tags == e) if self.choices[k] == 'walk']
            if walks:
                rate[e - 1] = float(np.mean([outcomes[k] == OUTCOME_SUCCESS for k in walks]))
        return rate

    def summary(self) -> dict:
        """Choices per epoch, outcomes and walking success: the run's summary.json body."""
        epochs = max([0, *self.epochs_started, *self.trial_epochs().tolist()])
        tags, outcomes = self.trial_epochs(), self.trial_outcomes()
        per_epoch = []
        for e in range(1, epochs + 1):
            idx = np.flatnonzero(tags == e)
            picked = [self.choices[k] for k in idx]
            walks = [k for k in idx if self.choices[k] == 'walk']
            per_epoch.append({
                'epoch': e,
                'choices': {o: picked.count(o) for o in OPTIONS},
                'successes': int(sum(outcomes[k] == OUTCOME_SUCCESS for k in idx)),
                'failures': int(sum(outcomes[k] == OUTCOME_FAILURE for k in idx)),
                'walks': len(walks),
                'walk_successes': int(sum(outcomes[k] == OUTCOME_SUCCESS for k in walks)),
            })
        return {
            'protocol_seen': self.protocol, 'condition_seen': self.condition,
            'done': self.done, 'epochs_run': epochs, 'trials': self.n_trials,
            'choices': {o: self.choices.count(o) for o in OPTIONS},
            'outcomes': {'success': int(np.sum(outcomes == OUTCOME_SUCCESS)),
                         'failure': int(np.sum(outcomes == OUTCOME_FAILURE)),
                         'none': int(np.sum(outcomes == OUTCOME_NONE))},
            'per_epoch': per_epoch,
            'q_values_end': None if self.q_values is None else self.q_values.tolist(),
        }


    # -- as a file ------------------------------------------------------------------------

    def to_record(self) -> dict:
        """Return everything the report reads of the run, as JSON data.

        Each table is ``{column name: values}`` (``pandas.DataFrame(record['outcomes'])`` names
        its columns): ``trial_tags`` (``epoch``, ``trial_in_epoch``: /experiment/trial),
        ``outcomes`` (``trial``, ``outcome``), ``affect`` (``trial``, ``frustration``,
        ``elated``), ``states`` (``trial``, ``state``); ``trial`` is the trial of the run.
        """
        def table(columns, rows):
            return {name: [row[i] for row in rows] for i, name in enumerate(columns)}
        return {
            'protocol': self.protocol, 'condition': self.condition, 'epoch': self.epoch,
            'epochs_started': self.epochs_started,
            'trial_tags': table(names.EXPERIMENT_TRIAL_FIELDS, self.trial_tags),
            'choices': self.choices,
            'outcomes': table(('trial', 'outcome'), sorted(self.outcomes.items())),
            'affect': table(('trial', 'frustration', 'elated'),
                            [(k, f, e) for k, (f, e) in sorted(self.affect.items())]),
            'states': table(('trial', 'state'), sorted(self.states.items())),
            'q_history': [q.tolist() for q in self.q_history], 'q_labels': self.q_labels,
            'reach_rates': None if self.reach_rates is None else _nan_none(self.reach_rates),
            'reach_distances_cm': self.reach_distances_cm, 'done': self.done_value,
            'end_ns': self.end_ns,
        }

    @classmethod
    def from_record(cls, record: dict, name: str = '', seed: Optional[int] = None) -> 'RunData':
        """Rebuild the RunData :meth:`to_record` wrote (the same trials, exactly)."""
        data = cls(name=name, seed=seed)
        data.protocol, data.condition = record['protocol'], record['condition']
        data.epoch, data.epochs_started = record['epoch'], list(record['epochs_started'])
        def rows(table):
            return zip(*table.values())
        data.trial_tags = [list(tag) for tag in rows(record['trial_tags'])]
        data.choices = list(record['choices'])
        data.outcomes = {int(k): int(v) for k, v in rows(record['outcomes'])}
        data.affect = {int(k): (float(f), bool(e)) for k, f, e in rows(record['affect'])}
        data.states = {int(k): int(v) for k, v in rows(record['states'])}
        data.q_history = [np.asarray(q, dtype=float) for q in record['q_history']]
        data.q_labels = list(record['q_labels'])
        rates = record['reach_rates']
        data.reach_rates = None if rates is None else np.asarray(
            [[math.nan if v is None else v for v in row] for row in rates], dtype=float)
        data.reach_distances_cm = list(record['reach_distances_cm'])
        data.done_value, data.end_ns = record['done'], int(record['end_ns'])
        return data


# ------------------------------------------------------------------------------- runs

# The topics a run's trials are rebuilt from (read from a bag, or subscribed to live).
TOPICS = names.RUN_TOPICS


class Run:
    """One run of the report: its data plus what the run folder says (seed, params)."""

    def __init__(self, data: RunData, protocol: str, condition: str, seed, params: dict,
                 complete: bool = True, notice: str = '', source: str = '', extra=None):
        self.data, self.protocol, self.condition, self.seed = data, protocol, condition, seed
        self.params, self.complete, self.notice, self.source = params, complete, notice, source
        self.extra = extra or {}
        self.from_bag = True  # read from its bag (False: from its run.json)

    def experimenter(self, name: str, default=None):
        """Return an experimenter parameter as the run's params file gives it, else ``default``."""
        return given(self.params, 'experimenter').get(name, default)

    def param(self, node: str, name: str):
        """Return the value node ``node``'s parameter ``name`` ran with.

        The run's params file's value, else the code default (the node ran with that);
        KeyError for a node or parameter the package does not have.
        """
        values = given(self.params, node)
        return values[name] if name in values else parameter_default(node, name)

    @property
    def finished(self) -> Optional[bool]:
        """Whether the run's summary.json says it finished (None: no summary.json, a bag alone).

        The launcher writes one saying not when a run starts and the run's own at its end.
        """
        said = self.extra.get('finished')
        return None if said is None else bool(said)

    @property
    def has_experiment(self) -> bool:
        """Whether an experimenter ran the run (what neony_report requires).

        True when its bag holds an ``/experiment/protocol`` or an ``/experiment/trial``
        message; a quick look (``neony_launch --trials``) records neither.
        """
        return self.data.protocol is not None or bool(self.data.trial_tags)

    @property
    def grid(self) -> dict:
        """The run's ``neony_launch --sweep`` grid point, ``{'node.param': value}`` ({}: none)."""
        return dict(self.extra.get('grid') or {})

    @property
    def grid_label(self) -> str:
        """The grid point as the run's folder name has it (``tau_min=0.5,tau_gain=10``)."""
        from neony_ros.config.overrides import point_label
        return point_label(self.grid) if self.grid else ''

    @property
    def condition_group(self) -> str:
        """The pool without the grid point: condition (or infant group), elation start."""
        if self.protocol == 'infant':
            return f'infant {self.experimenter("group", self.condition)}'
        start = self.experimenter('elation_from_epoch', 0) or 0
        if self.condition == 'elation' and start:
            return f'elation from epoch {start}'
        return self.condition

    @property
    def group(self) -> str:
        """How runs are pooled: condition (or infant group), elation start, grid point."""
        if self.grid:
            return f'{self.condition_group} {self.grid_label}'
        return self.condition_group

    @property
    def onset_epoch(self) -> int:
        """The walking onset epoch of the run."""
        return int(self.experimenter('onset_epoch', DEFAULT_ONSET_EPOCH))

    @property
    def epochs(self) -> int:
        """Epochs the run was meant to have (those it ran, if not said)."""
        return int(self.experimenter('epochs', 0) or self.data.summary()['epochs_run'])


def group_runs(runs: Iterable[Run]) -> Dict[str, List[Run]]:
    """Return the runs pooled by :attr:`Run.group`, in first-seen order."""
    groups: Dict[str, List[Run]] = {}
    for run in runs:
        groups.setdefault(run.group, []).append(run)
    return groups


def after_onset_shares(run: Run) -> Dict[str, float]:
    """Share of each choice over the epochs after onset (the paper's epochs 41-100)."""
    shares = run.data.choice_shares(run.epochs)[run.onset_epoch:]
    mean = mean_band(shares)[0] if len(shares) else np.full(3, math.nan)
    return {o: float(v) for o, v in zip(OPTIONS, mean)}


def decided_elated(run: Run) -> np.ndarray:
    """Whether each trial was decided (and learned) elated: the state after the trial before."""
    return np.concatenate([[0.0], run.data.elated()])[:run.data.n_trials]


def elated_per_epoch(run: Run) -> np.ndarray:
    """[epochs] share of each epoch's trials decided while elated (NaN: no trial)."""
    tags, elated = run.data.trial_epochs(), decided_elated(run)
    return np.array([float(elated[tags == e].mean()) if np.any(tags == e) else math.nan
                     for e in range(1, run.epochs + 1)])


def infant_reach_rates(run: Run) -> Dict[tuple, float]:
    """{(distance cm, time): share of presentations with a reach} of one infant run.

    From the experimenter's ``/experiment/reach_rates`` (percent, distance x time): it knows
    each presentation's nominal distance; a distance not shown at a time is NaN and left out.
    """
    rates = run.data.reach_rates
    if rates is None:
        return {}
    distances = run.data.reach_distances_cm or list(range(rates.shape[0]))
    return {(d, t + 1): float(rates[i, t]) / 100.0 for i, d in enumerate(distances)
            for t in range(rates.shape[1]) if not math.isnan(rates[i, t])}


def elated_in_test(run: Run) -> Optional[float]:
    """Share of an infant run's test presentations (epochs 1..) decided while elated."""
    tags = run.data.trial_epochs()
    test = decided_elated(run)[:len(tags)][tags >= 1]
    return rounded(test.mean()) if len(test) else None


def find_bag(path: Path) -> Path:
    """Return a run folder's ``bag/`` or the bag folder itself."""
    path = Path(path)
    if (path / 'bag').is_dir():
        return path / 'bag'
    return path


def _run_folder(path: Path) -> tuple:
    """Return ``(the run folder, its bag)`` of a run folder or a bag folder."""
    bag = find_bag(path)
    folder = bag.parent if bag.name == 'bag' or (bag.parent / 'params.yaml').exists() else bag
    return folder, bag


def run_summary(path: Path) -> dict:
    """Return the launcher's summary.json of a run folder (or of a bag's), {} if it has none."""
    folder, _ = _run_folder(Path(path))
    if not (folder / 'summary.json').exists():
        return {}
    return json.loads((folder / 'summary.json').read_text())


def read_run(path: Path) -> Run:
    """Read one run (a run folder or a bag folder): from its ``run.json``, else its bag.

    A run folder's :data:`RUN_RECORD` holds what the report reads of its bag; it is used when
    it was written from the bag the folder holds now (:func:`bag_fingerprint`), and the bag is
    read otherwise (:attr:`Run.from_bag` says which).
    """
    path = Path(path)
    folder, bag = _run_folder(path)
    params = {}
    if (folder / 'params.yaml').exists():
        params = load_yaml((folder / 'params.yaml').read_text()) or {}
    extra = run_summary(path)
    name, seed = extra.get('run', folder.name), extra.get('seed')
    record = _matching_record(folder / RUN_RECORD, bag)
    if record is not None:
        data = RunData.from_record(record['data'], name, seed)
        complete, notice = record['bag']['complete'], record['bag']['notice']
    else:
        data, facts = read_bag_data(bag, name, seed)
        complete, notice = facts['bag_complete'], facts.get('bag_notice', '')
    exp = given(params, 'experimenter')
    protocol = data.protocol or exp.get('protocol') or extra.get('protocol') or 'robot'
    condition = data.condition or exp.get('condition') or extra.get('condition') or '?'
    seed = extra.get('seed', exp.get('seed'))
    run = Run(data, protocol, condition, seed, params, complete=complete, notice=notice,
              source=str(path), extra=extra)
    run.from_bag = record is None
    return run


#: The file beside a run's bag that holds what the report reads of it.
RUN_RECORD = 'run.json'
#: /2: each table a mapping of named columns (/1, rows without names, is read from the bag).
RUN_RECORD_FORMAT = 'neony_ros.run/2'


def bag_fingerprint(bag_dir: Path) -> list:
    """Return the bag's files, sizes and modification times: what a record was made from."""
    files = sorted(p for p in Path(bag_dir).iterdir() if p.is_file())
    return [[p.name, p.stat().st_size, p.stat().st_mtime_ns] for p in files]


def _matching_record(path: Path, bag: Path) -> Optional[dict]:
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get('format') != RUN_RECORD_FORMAT:
        return None
    try:
        same = record['bag']['files'] == bag_fingerprint(bag)
    except (OSError, KeyError, TypeError):
        return None
    return record if same else None


def read_bag_data(bag: Path, name: str = '', seed: Optional[int] = None) -> tuple:
    """Read a bag's trials with the project's reader: (RunData, the bag's facts)."""
    from neony_ros.bag import BagReader

    with BagReader(bag) as reader:
        data = RunData(name=name, seed=seed)
        wanted = [t for t in TOPICS if t in reader.topics]
        for topic, msg, t_ns in reader.deserialized(topics=wanted):
            data.add(topic, msg, t_ns)
        facts = {'bag_complete': bool(reader.complete),
                 'bag_messages': int(reader.message_count),
                 'sim_time_s': round(reader.duration_ns / 1e9, 3)}
        if reader.notice:
            facts['bag_notice'] = reader.notice
    return data, facts


def write_run_record(folder: Path) -> dict:
    """Read the run's bag once and write :data:`RUN_RECORD` beside it; return the bag's facts.

    The record holds the trials (:meth:`RunData.to_record`: choices, outcomes, affect, decision
    states, Q-values, reach rates) and the bag's completeness, stamped with
    :func:`bag_fingerprint`, so that :func:`read_run` need not open the bag again. Its tables
    have named columns (``pd.DataFrame(json.load(f)['data']['outcomes'])``); one row per
    trial of whole runs is :func:`neony_ros.analysis.frames.trials`.
    """
    folder = Path(folder)
    bag = folder / 'bag'
    data, facts = read_bag_data(bag)
    record = {'format': RUN_RECORD_FORMAT,
              'bag': {'files': bag_fingerprint(bag), 'complete': facts['bag_complete'],
                      'notice': facts.get('bag_notice', '')},
              'data': data.to_record()}
    (folder / RUN_RECORD).write_text(json.dumps(record, separators=(',', ':')) + '\n')
    return facts
