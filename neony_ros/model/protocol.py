"""The paper's two protocols as schedules: which object distance each trial shows, and when.

Pure: no rclpy, no physics. The experimenter node turns a schedule into placements and
``/decision/act`` calls; tests check the schedules on their own.

**Robot protocol** (paper Sec. V). ``epochs`` epochs of ``trials_per_epoch`` trials. Until the
walking onset the object is *close* or *far*; the first trial's distance is drawn with equal
odds and before every later trial it switches with probability ``switch_probability`` (paper:
0.4). The onset happens once ``onset_epoch`` epochs are complete (paper: 40), so epochs
1..``onset_epoch`` are the young robot's and every later epoch shows only the far object.
Conditions: ``no_elation`` (the affect node's ``elation_mode`` off throughout), ``elation``
(off until ``elation_from_epoch`` epochs are complete, then on; default 0 = on for the whole
run, the paper's simulation), ``dynamic`` (the affect node's detector of the paper's elation
decides throughout), ``any_spell`` (the older detector, elation after any frustrated spell,
decides throughout).
Epochs are counted the same way for the onset and for elation: "from epoch 40" means once 40
epochs are done, so ``elation_from_epoch = onset_epoch`` switches both together.

**Infant protocol** (paper Sec. II). A ball at 30, 37, 47, 60 and 70 cm, scaled to the robot by
arm length (robot arm / infant arm). One sequence is 9 presentations: the first two and the
last two are the close distances 30 and 37 cm (each pair in a random order), the five in the
middle are the five distances in a pseudo-random order (a permutation that never shows the
same distance twice in a row). The sequence is repeated ``infant_repetitions`` times (paper: up
to 3), so the far distances are met once per repetition: "time" 1, 2, 3 of the paper's Fig. 2.
Before the test a group's prior experience (``infant_prior_trials`` presentations at the
distances of :data:`GROUPS`) runs through the same nodes as epoch 0. docs/experiment.md says
how each group maps onto the model and why.

**Infant groups as stages of one robot's life** (``infant_history`` ``life``). Instead of a
group's prior presentations and its elation set by hypothesis, each group is the ``dynamic``
robot of the robot protocol at a stage of its own history (:func:`life_stage`), lived as
epoch 0 through the same nodes, then seated (``mature`` false) for the same test sequences
with its detector still deciding (``elation_mode`` dynamic): the 9-month-old has lived
``life_nine_month_epochs`` young epochs, the non-walker all ``onset_epoch`` young epochs, the
walker with help the young epochs and then walking (far object only) until its first detected
elation in a walking trial, the walker without help ``life_walker_trials`` trials beyond that.
A walker whose elation never comes within ``epochs`` epochs is seated at the end of them (the
experimenter says so). So the walkers' elation is detected, not set.
"""

from dataclasses import dataclass, replace
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from neony_ros.names import (
    CONDITIONS,
    DEFAULT_ONSET_EPOCH,
    GROUP_NAMES,
    OPTIONS,
    PROTOCOLS,
    SEED_MAX,
)
from neony_ros.params import param

#: How near the decision node's reported distance must be to a placement's to acknowledge it
#: (the sim computes it from the same numbers).
PLACED_MATCH_M = 1e-9

#: The other nodes' parameters the experimenter sets during a run, through their parameter
#: services (at the first epoch, and again whenever the schedule changes them), per protocol:
#: ``node.param`` -> the experimenter's own parameters that decide the value (:class:`Trial`'s
#: ``mature``, ``elation_mode`` and ``interest``). A value given to one of them before the run
#: is overwritten, so the launcher refuses it.
DRIVEN = {
    'robot': {'walking.mature': ('onset_epoch',), 'sim.mature': ('onset_epoch',),
              'affect.elation_mode': ('condition', 'elation_from_epoch')},
    'infant': {'walking.mature': ('group', 'infant_history'),
               'sim.mature': ('group', 'infant_history'),
               'affect.elation_mode': ('group', 'infant_history'),
               'decision.interest': ('group', 'infant_interest')},
}

#: The infant study's distances (cm) and which of them the infants could reach.
INFANT_DISTANCES_CM = (30, 37, 47, 60, 70)
INFANT_CLOSE_CM = (30, 37)


@dataclass(frozen=True)
class Group:
    """How one infant group of the study is modelled (docs/experiment.md says why)."""

    elation_mode: str          # the affect node's elation_mode during prior and test
    prior_distances_cm: Tuple[int, ...]  # where the prior presentations are drawn from
    interested: bool           # heightened interest in distal objects: decision 'interest'
    description: str


GROUPS: Dict[str, Group] = {
    'nine_month': Group(
        'off', INFANT_DISTANCES_CM, False,
        '9-month-old: seated experience at every distance, no heightened interest in distal '
        'objects, failures learned from'),
    'non_walker': Group(
        'off', INFANT_CLOSE_CM, True,
        '12-month-old non-walker: far objects newly interesting (interest, no prior at far '
        'distances), failures learned from'),
    # Both walker groups are elated throughout: the paper's hypothesis (walkers are in the
    # elation of newly gained control during the session) written into the model, not a result
    # of it. Nothing in the session could trigger the detector: no far ball is ever got.
    'walker_with_help': Group(
        'on', INFANT_CLOSE_CM, True,
        '12-month-old walking with help: as the non-walker, elated (failures ignored) '
        'throughout, by hypothesis'),
    'walker_without_help': Group(
        'on', INFANT_CLOSE_CM, True,
        '12-month-old walking alone: as the non-walker, elated (failures ignored) '
        'throughout, by hypothesis'),
}
assert tuple(GROUPS) == GROUP_NAMES, 'neony_ros.names.GROUP_NAMES lists the groups'


#: How an infant group's history before the test is made (``infant_history``).
INFANT_HISTORIES = ('prior', 'life')


@dataclass(frozen=True)
class LifeStage:
    """Where in the robot's life a group is seated for the test (``infant_history`` life)."""

    epochs: int                  # robot-protocol epochs lived at most (young ones, or the cap)
    after_elation: Optional[int]  # end this many trials after the first elated walking trial


def life_stage(config: 'ExperimenterConfig') -> LifeStage:
    """Return the configured group's stage of life (see the module's docstring)."""
    c = config
    if c.group == 'nine_month' and c.life_nine_month_epochs > c.onset_epoch:
        raise ValueError(f'life_nine_month_epochs ({c.life_nine_month_epochs}) must be at most '
                         f'onset_epoch ({c.onset_epoch}): a 9-month-old cannot walk yet.')
    if c.epochs <= c.onset_epoch and c.group.startswith('walker'):
        raise ValueError(f"a walker's life needs epochs after the onset: epochs ({c.epochs}) "
                         f'must exceed onset_epoch ({c.onset_epoch}).')
    return {
        'nine_month': LifeStage(c.life_nine_month_epochs, None),
        'non_walker': LifeStage(c.onset_epoch, None),
        'walker_with_help': LifeStage(c.epochs, 0),
        'walker_without_help': LifeStage(c.epochs, c.life_walker_trials),
    }[c.group]


@dataclass(frozen=True)
class ExperimenterConfig:
    """Parameters of the experimenter node; ``config/neony.yaml`` mirrors these defaults."""

    protocol: str = param('robot', "Which protocol: 'robot' (paper Sec. V, epochs until and "
                          "after the walking onset) or 'infant' (paper Sec. II, the reaching "
                          'study).', choices=PROTOCOLS, read_only=True)
    condition: str = param(
        'no_elation', "Robot protocol: 'no_elation' (affect elation_mode off), 'elation' (on "
        "from elation_from_epoch), 'dynamic' (the affect node's detector of the paper's "
        "elation decides), 'any_spell' (the detector before 2026-12-23 decides).",
        choices=CONDITIONS, read_only=True)
    group: str = param(
        'non_walker', 'Infant protocol: the simulated group (see docs/experiment.md).',
        choices=GROUP_NAMES, read_only=True)
    seed: int = param(0, 'Seed of the schedule (close/far switches, infant orders) and of '
                      'the placement jitter.', low=0, high=SEED_MAX, read_only=True)
    epochs: int = param(100, 'Robot protocol: number of epochs.', low=1, high=100000,
                        read_only=True)
    trials_per_epoch: int = param(10, 'Robot protocol: trials (one /decision/act each) per '
                                  'epoch.', low=1, high=10000, read_only=True)
    onset_epoch: int = param(
        DEFAULT_ONSET_EPOCH, 'Robot protocol: walking onset once this many epochs are complete '
        "(paper: 40); the walking node's 'mature' is set true then and only the far object is "
        'shown.',
        low=0, high=100000, read_only=True)
    switch_probability: float = param(
        0.4, 'Robot protocol: probability that the object switches between close and far '
        'before a trial, until the onset (paper: 0.4).', low=0.0, high=1.0, read_only=True)
    elation_from_epoch: int = param(
        0, "Condition 'elation': elation_mode is on once this many epochs are complete "
        "(0 = the whole run, the paper's simulation).", low=0, high=100000, read_only=True)
    close_distance_m: float = param(
        0.17, 'Robot protocol: close object distance (m, horizontal from the torso centre); '
        'inside the reach (0.13-0.22 m).', low=0.0, high=5.0, read_only=True)
    far_distance_m: float = param(
        0.40, 'Robot protocol: far object distance (m); out of reach, reachable by walking.',
        low=0.0, high=5.0, read_only=True)
    jitter_m: float = param(
        0.005, 'Placement jitter (m): seeded uniform offsets in [-jitter, jitter] ahead and '
        'sideways.', low=0.0, high=0.1, read_only=True)
    object_height_m: float = param(
        0.375, 'Ball centre height (m): chest height of the standing robot.', low=0.05,
        high=0.6, read_only=True)
    infant_arm_m: float = param(
        0.35, "Infant protocol: the infant's shoulder-to-fingertip length (m); distances scale "
        "by the robot's arm (from the MJCF, 0.165 m) over this. 0.35 m keeps the study's close "
        "37 cm inside the seated robot's reach (0.18 m; docs/experiment.md).", low=0.05,
        high=2.0, read_only=True)
    infant_jitter_m: float = param(
        0.002, 'Infant protocol: placement jitter (m), as jitter_m; small, so each scaled '
        'distance stays in one decision state (60 cm is 0.283 m, 3 mm above the 0.28 m edge).',
        low=0.0, high=0.1, read_only=True)
    infant_repetitions: int = param(
        3, 'Infant protocol: how often the 9-presentation sequence is repeated (paper: up to '
        '3).', low=1, high=100, read_only=True)
    infant_interest: float = param(
        20.0, "Infant protocol: the decision node's 'interest' for the groups with a heightened "
        'interest in distal objects (the 12-month-olds, see GROUPS); the others get 0. Set on '
        'the decision node before the first presentation.', low=0.0, high=1000.0,
        read_only=True)
    infant_prior_trials: int = param(
        30, "Infant protocol: presentations of prior experience before the test, at the "
        "group's prior distances (0 = a naive decision layer).", low=0, high=100000,
        read_only=True)
    infant_history: str = param(
        'prior', "Infant protocol: a group's history before the test: 'prior' (its prior "
        "presentations, the walkers elated by hypothesis) or 'life' (the dynamic robot of the "
        'robot protocol lived to the stage of life of the group, its elation detected; '
        'docs/experiment.md).', choices=INFANT_HISTORIES, read_only=True)
    life_nine_month_epochs: int = param(
        10, "Infant protocol, history 'life': young epochs of the robot protocol a 9-month-old "
        'has lived (at most onset_epoch).', low=0, high=100000, read_only=True)
    life_walker_trials: int = param(
        150, "Infant protocol, history 'life': trials a walker without help has lived after "
        'its first detected elation in a walking trial.', low=0, high=1000000,
        read_only=True)
    service_timeout_s: float = param(
        600.0, 'Wall-clock limit (s) for one /decision/act (a walk plus a reach) or a sim '
        'service to answer; past it the run stops with one sentence.', low=0.001,
        high=86400.0, read_only=True)
    exit_when_done: bool = param(
        False, 'Whether the node exits (code 0) once the run is done; otherwise it keeps '
        'serving its latched results until stopped. A run stopped on an error always exits '
        '(code 1).', read_only=True)
    start_timeout_s: float = param(
        60.0, 'Wall-clock limit (s) for the other nodes (sim, decision, affect, walking) to '
        'appear and for an acknowledgement of a placement.', low=0.001, high=3600.0,
        read_only=True)
    place_subscribers: int = param(
        1, 'Subscriptions that must have matched /object/place before the first placement: '
        "the sim's, plus 1 for a recorder (neony_launch sets 2 when it records), so that no "
        'placement is missing from the bag (a writer new to the graph is matched by each '
        'reader in its own time; what goes out before is lost to that reader).', low=1,
        high=1000, read_only=True)
    trial_subscribers: int = param(
        0, 'Subscriptions that must have matched /experiment/trial before the first trial '
        '(neony_launch sets 1 for its own reader, 2 when it records): a reader that matches '
        "the experimenter's new writer late gets the first trial tags late, as the latched "
        "history, and a run's timing from them is wrong; 0 = do not wait.", low=0,
        high=1000, read_only=True)


@dataclass(frozen=True)
class Trial:
    """One presentation: where the object goes and in what state the robot meets it."""

    epoch: int            # robot: 1..epochs; infant: 0 = prior, 1..repetitions = "time"
    index: int            # 1-based within the epoch
    label: str            # 'close'/'far' (robot) or the infant distance in cm, e.g. '60'
    distance_m: float     # nominal distance ahead of the torso centre (m), before jitter
    dx_m: float           # jittered offset ahead of the torso centre (m)
    dy_m: float           # jittered offset to the left (m)
    mature: bool          # the walking node's 'mature' during this trial
    elation_mode: str     # the affect node's 'elation_mode' during this trial
    interest: Optional[float] = None  # the decision node's 'interest' (None: left as set)
    #: Life before an infant test: the trial ends the life this many trials after the first
    #: elated walking trial (None: not a life trial, or one that does not wait for elation).
    after_elation: Optional[int] = None

    @property
    def placed_distance_m(self) -> float:
        """Horizontal distance of the placement from the torso centre (what the sim reports)."""
        return float(np.hypot(self.dx_m, self.dy_m))


def elation_mode_for(condition: str, epochs_done: int, elation_from_epoch: int) -> str:
    """Return the affect node's ``elation_mode`` once ``epochs_done`` epochs are complete."""
    if condition not in CONDITIONS:
        raise ValueError(f'condition {condition!r} is not one of {", ".join(CONDITIONS)}.')
    if condition == 'no_elation':
        return 'off'
    if condition in ('dynamic', 'any_spell'):
        return condition  # the affect node's detector of that name decides
    return 'on' if epochs_done >= elation_from_epoch else 'off'


def _jitter(rng: np.random.Generator, jitter_m: float) -> Tuple[float, float]:
    # Always two draws, so the schedule's random stream does not depend on jitter_m.
    a, b = rng.uniform(-1.0, 1.0, size=2)
    return float(a * jitter_m), float(b * jitter_m)


def robot_schedule(config: ExperimenterConfig) -> List[Trial]:
    """Every trial of the robot protocol, in order (deterministic in ``config.seed``)."""
    c = config
    rng = np.random.default_rng([c.seed, 1])
    far = bool(rng.random() < 0.5)
    trials = []
    for epoch in range(1, c.epochs + 1):
        mature = epoch > c.onset_epoch
        mode = elation_mode_for(c.condition, epoch - 1, c.elation_from_epoch)
        for index in range(1, c.trials_per_epoch + 1):
            first = epoch == 1 and index == 1
            switch = bool(rng.random() < c.switch_probability)  # drawn every trial: one stream
            if mature:
                far = True
            elif not first and switch:
                far = not far
            nominal = c.far_distance_m if far else c.close_distance_m
            jx, jy = _jitter(rng, c.jitter_m)
            trials.append(Trial(epoch, index, 'far' if far else 'close', nominal,
                                nominal + jx, jy, mature, mode))
    return trials


def infant_scale(robot_arm_m: float, infant_arm_m: float) -> float:
    """Robot distance per infant distance: the ratio of arm lengths."""
    if not (robot_arm_m > 0 and infant_arm_m > 0):
        raise ValueError('arm lengths must be positive numbers of metres.')
    return robot_arm_m / infant_arm_m


def infant_sequence(rng: np.random.Generator) -> List[int]:
    """One sequence of 9 distances (cm): 2 close, the 5 in a pseudo-random order, 2 close."""
    head = list(rng.permutation(INFANT_CLOSE_CM))
    tail = list(rng.permutation(INFANT_CLOSE_CM))
    while True:
        middle = list(rng.permutation(INFANT_DISTANCES_CM))
        order = head + middle + tail
        if all(a != b for a, b in zip(order, order[1:])):
            return [int(cm) for cm in order]


def infant_schedule(config: ExperimenterConfig, robot_arm_m: float) -> List[Trial]:
    """Return the prior presentations (epoch 0), then the test sequences (epochs 1..n)."""
    c = config
    group = GROUPS[c.group]
    scale = infant_scale(robot_arm_m, c.infant_arm_m)
    interest = c.infant_interest if group.interested else 0.0
    rng = np.random.default_rng([c.seed, 2])
    trials = []

    def add(epoch, index, cm):
        nominal = cm / 100.0 * scale
        jx, jy = _jitter(rng, c.infant_jitter_m)
        trials.append(Trial(epoch, index, str(cm), nominal, nominal + jx, jy, False,
                            group.elation_mode, interest))

    prior = rng.choice(group.prior_distances_cm, size=c.infant_prior_trials)
    for i, cm in enumerate(prior, start=1):
        add(0, i, int(cm))
    for time in range(1, c.infant_repetitions + 1):
        for i, cm in enumerate(infant_sequence(rng), start=1):
            add(time, i, cm)
    return trials


def life_schedule(config: ExperimenterConfig, robot_arm_m: float) -> List[Trial]:
    """Return a group's life (epoch 0, the robot protocol's dynamic trials), then its test.

    The life is :func:`robot_schedule` in condition ``dynamic`` for the stage's epochs,
    renumbered as epoch 0 (trial 1, 2, ...); walkers' life trials carry ``after_elation`` (the
    experimenter ends the life that many trials after the first elated walking trial). The
    test is :func:`infant_schedule`'s, seated, with the detector deciding and the group's
    interest.
    """
    stage = life_stage(config)
    robot = replace(config, condition='dynamic', epochs=stage.epochs)
    life = [replace(t, epoch=0, index=i, interest=None,
                    after_elation=stage.after_elation if t.mature else None)
            for i, t in enumerate(robot_schedule(robot) if stage.epochs else [], start=1)]
    seated = replace(config, infant_prior_trials=0)
    test = [replace(t, elation_mode='dynamic')
            for t in infant_schedule(seated, robot_arm_m)]
    return life + test


def schedule(config: ExperimenterConfig, robot_arm_m: float) -> List[Trial]:
    """Return the schedule of the configured protocol."""
    if config.protocol == 'robot':
        return robot_schedule(config)
    if config.protocol == 'infant':
        if config.infant_history == 'life':
            return life_schedule(config, robot_arm_m)
        return infant_schedule(config, robot_arm_m)
    raise ValueError(f'protocol {config.protocol!r} is not one of {", ".join(PROTOCOLS)}.')


def reach_rates(trials: Sequence[Trial], choices: Sequence[str],
                repetitions: int) -> np.ndarray:
    """Percentage of test presentations with a reach, per distance (rows) and time (columns).

    A reach is the decision choosing ``reach`` (an arm extension towards the ball, whatever
    its outcome: the study scored reaching movements, not contacts). NaN where a distance was
    not shown at that time.
    """
    if len(trials) != len(choices):
        raise ValueError(f'{len(trials)} trials but {len(choices)} choices.')
    hits = np.zeros((len(INFANT_DISTANCES_CM), repetitions))
    shown = np.zeros_like(hits)
    for trial, choice in zip(trials, choices):
        if trial.epoch < 1:
            continue
        row = INFANT_DISTANCES_CM.index(int(trial.label))
        shown[row, trial.epoch - 1] += 1
        hits[row, trial.epoch - 1] += choice == 'reach'
    with np.errstate(invalid='ignore', divide='ignore'):
        return np.where(shown > 0, 100.0 * hits / np.maximum(shown, 1), np.nan)


def choice_shares(choices: Sequence[str]) -> Dict[str, float]:
    """Fraction of each option among ``choices`` (0 for every option when there are none)."""
    n = len(choices)
    return {o: (sum(c == o for c in choices) / n if n else 0.0) for o in OPTIONS}

