"""Soak: many trials through the multi-process graph with recording; memory and lost messages.

``python -m neony_ros.bench.soak [--trials 10000]`` (``make soak``) runs ONE run of the robot
protocol with the launcher's own machinery (:func:`neony_ros.launch.run_one`: every node its
own process, ``use_sim_time``, the recorder on) for ``--trials`` trials, and meanwhile samples
the resident memory (``VmRSS`` of ``/proc/<pid>/status``) of every node process, and of this
process (the launcher's side), every ``--interval`` seconds. At the end it prints:

- trials done, wall time, trials/s;
- per process: RSS after the warm-up (the first sample at or after ``--warmup`` trials), at
  the end (the last sample with every node alive), the peak, and the growth per 1,000 trials,
  against ``--bound-mib`` (MiB per 1,000 trials; exceeded: exit 1);
- every sample in ``rss.csv`` of the run folder (wall s, trials, kB per process);
- lost messages: every node prints when it stops how many messages it published per topic
  (:func:`neony_ros.ros.counting.published_line`); for every *lossless* topic (the project's
  event and trace QoS: reliable with a 1000-deep history, ``neony_ros.ros.topics``) the bag
  must hold exactly what its publishers published (any difference: exit 1). Latched state
  topics (history depth 1: the current value) and the sampled sensor streams (``/clock``,
  ``/joint_states``, ``/neony/odom``, ``/sim/real_time_factor``, which the idle sim
  republishes on a wall-clock timer before the recorder subscribes and after it stops) are
  shown, not checked.

The condition is ``no_elation`` with the onset never reached (``onset_epoch`` = epochs): the
young robot's close/far schedule all run long, so every 1,000 trials do the same work (about
half are physical reaches, the rest mostly "no response"); a walking onset would change the
per-trial work half-way and blur memory growth with a change of workload, and the elation
condition's walking episodes make a trial several times dearer.
"""

import argparse
import csv
from datetime import datetime
import json
import os
from pathlib import Path
import platform
import sys
import threading
import time

import psutil

from neony_ros.config.registry import GRAPH_EXECUTABLES, node_of
from neony_ros.launch import DomainBusy, pick_domains, run_one, RunFailed, RunSpec
from neony_ros.launch.processes import CONTAINER, CONTAINER_LOG
from neony_ros.names import ROS_SYSTEM_TOPICS
from neony_ros.paths import default_params_file

#: The bound on memory growth (MiB per 1,000 trials), per node process; see docs/performance.md:
#: measured at most 0.37 (the experimenter, which keeps a record of every trial by design);
#: the timer references rclpy 7.1 kept (three per trial, 0.81 in the experimenter) fail it.
BOUND_MIB_PER_1000 = 0.5
LAUNCHER = 'neony_launch (this process)'
# rclpy's own topics: /parameter_events is published from Python (counted) by every node from
# its first parameter on, before the recorder has matched the new node (as with rosbag2);
# /rosout is published by rcl (not counted). Neither is the project's data.
SYSTEM_TOPICS = ROS_SYSTEM_TOPICS


def rss_kib(pid: int):
    """Return the resident memory of a process (KiB); None once gone."""
    try:
        return psutil.Process(pid).memory_info().rss // 1024
    except psutil.Error:
        return None


def node_children(parent: int) -> dict:
    """Return ``{executable: pid}`` of the node processes that are children of ``parent``.

    A container (``neony_launch --compose``) counts as one, ``neony_container``.
    """
    found = {}
    try:
        children = psutil.Process(parent).children()
    except psutil.Error:
        return found
    for child in children:
        try:
            argv = child.cmdline()
        except psutil.Error:
            continue  # gone meanwhile
        for arg in argv:
            name = os.path.basename(arg)
            if name in GRAPH_EXECUTABLES or name == CONTAINER:
                found[name] = child.pid
                break
    return found


class Sampler(threading.Thread):
    """Samples the RSS of every node process and of this process at a fixed interval."""

    def __init__(self, interval_s: float, trials_done):
        super().__init__(daemon=True, name='rss-sampler')
        self.interval_s = interval_s
        self.trials_done = trials_done  # callable: trials done so far (an estimate)
        self.samples = []  # (wall s, trials, {process: kB})
        self.pids = {}
        self._halt = threading.Event()
        self.t0 = time.monotonic()

    def run(self) -> None:
        me = os.getpid()
        while not self._halt.is_set():
            self.pids.update(node_children(me))
            sample = {exe: rss_kib(pid) for exe, pid in self.pids.items()}
            sample[LAUNCHER] = rss_kib(me)
            self.samples.append((time.monotonic() - self.t0, self.trials_done(),
                                 {k: v for k, v in sample.items() if v is not None}))
            self._halt.wait(self.interval_s)

    def stop(self) -> None:
        self._halt.set()
        self.join()


def memory_table(samples, warmup: int, total_nodes: int):
    """Per process: (kB at start, trials then, kB at end, trials then, peak kB).

    Start is the first sample at or after ``warmup`` trials; end the last sample in which
    every node process was alive (``total_nodes`` of them), i.e. before the stop.
    """
    alive = [s for s in samples if len(s[2]) - 1 >= total_nodes]
    started = [s for s in alive if s[1] >= warmup]
    if not started:
        return {}
    first, last = started[0], alive[-1]
    table = {}
    for proc in first[2]:
        peak = max(s[2].get(proc, 0) for s in alive)
        table[proc] = (first[2][proc], first[1], last[2].get(proc), last[1], peak)
    return table


def write_samples(samples, path: Path) -> None:
    """Write every sample as CSV: wall s, trials, then one kB column per process."""
    procs = sorted({p for _, _, sample in samples for p in sample})
    with open(path, 'w', newline='') as stream:
        out = csv.writer(stream)
        out.writerow(['wall_s', 'trials', *procs])
        for t, trials, sample in samples:
            out.writerow([f'{t:.1f}', trials, *(sample.get(p, '') for p in procs)])


def lossless_topics() -> dict:
    """``{topic: qos name}`` of the project's topics and what their QoS promises."""
    from neony_ros.ros import topics as ifc

    kinds = {id(ifc.EVENTS): 'events', id(ifc.TRACE): 'trace', id(ifc.LATCHED): 'latched',
             id(ifc.STREAM): 'stream'}
    return {t.name: kinds.get(id(t.qos), 'other') for t in vars(ifc).values()
            if isinstance(t, ifc.Topic)}


def compare_counts(published: dict, bag_counts: dict) -> list:
    """Rows (topic, kind, published, in bag, checked, ok) for every topic a node published.

    ``published``: {node: {topic: n}}. Lossless (events and trace QoS) topics must match
    exactly; the others are shown.
    """
    kinds = lossless_topics()
    per_topic = {}
    for counts in published.values():
        for topic, n in counts.items():
            per_topic[topic] = per_topic.get(topic, 0) + n
    rows = []
    for topic in sorted(per_topic):
        kind = kinds.get(topic, 'system' if topic in SYSTEM_TOPICS else 'other')
        checked = kind in ('events', 'trace')
        n_bag = bag_counts.get(topic, 0)
        rows.append((topic, kind, per_topic[topic], n_bag, checked,
                     (not checked) or n_bag == per_topic[topic]))
    return rows


def _parse(argv):
    """Parse the command line; a parser error for a soak that cannot be run."""
    parser = argparse.ArgumentParser(prog='python -m neony_ros.bench.soak',
                                     description=__doc__.split('\n\n')[0])
    parser.add_argument('--trials', type=int, default=10000, help='trials (default 10000)')
    parser.add_argument('--trials-per-epoch', type=int, default=50,
                        help='trials per epoch; --trials must be a multiple (default 50)')
    parser.add_argument('--seed', type=int, default=0, help='the run seed (default 0)')
    parser.add_argument('--warmup', type=int, default=500,
                        help='trials before the start RSS is taken (default 500)')
    parser.add_argument('--interval', type=float, default=2.0,
                        help='seconds between RSS samples (default 2)')
    parser.add_argument('--bound-mib', type=float, default=BOUND_MIB_PER_1000,
                        help='allowed RSS growth per node process, MiB per 1,000 trials '
                             f'(default {BOUND_MIB_PER_1000:g})')
    parser.add_argument('--compose', action='store_true',
                        help="the run's nodes in one process (neony_launch --compose)")
    parser.add_argument('--out', type=Path, default=Path('runs/soak'),
                        help='folder of the run folder (default runs/soak; replaced)')
    args = parser.parse_args(argv)
    if args.trials < 1 or args.trials_per_epoch < 1 or args.trials % args.trials_per_epoch:
        parser.error(f'--trials ({args.trials}) must be a positive multiple of '
                     f'--trials-per-epoch ({args.trials_per_epoch}).')
    if args.interval <= 0 or args.warmup < 0 or args.warmup >= args.trials:
        parser.error('--interval must be > 0 and --warmup in [0, --trials).')
    return args


def _run(args):
    """Run the soak's one long run with the RSS sampler; (folder, sampler, t0), None if failed."""
    epochs = args.trials // args.trials_per_epoch
    domain = os.environ.get('ROS_DOMAIN_ID')
    domain = int(domain) if domain else pick_domains(1, avoid=0)[0]
    spec = RunSpec(protocol='robot', condition='no_elation', seed=args.seed, epochs=epochs,
                   out=str(args.out), params_file=str(default_params_file()),
                   domain_id=domain, force=True, compose=args.compose,
                   experimenter={'trials_per_epoch': args.trials_per_epoch,
                                 'onset_epoch': epochs})
    done = {'trials': 0, 't_first': None}
    t0 = time.monotonic()

    def trials_done():
        return done['trials']

    sampler = Sampler(args.interval, trials_done)
    next_line = [1000]

    def progress(ev):
        trials = (int(ev['epoch']) - 1) * args.trials_per_epoch
        if done['t_first'] is None:
            done['t_first'] = time.monotonic()
        done['trials'] = trials
        if trials >= next_line[0]:
            next_line[0] = (trials // 1000 + 1) * 1000
            wall = time.monotonic() - done['t_first']
            last = sampler.samples[-1][2] if sampler.samples else {}
            mem = ' '.join(f'{node_of(p, p if p == CONTAINER else "launcher")} '
                           f'{kb / 1024:.0f}'
                           for p, kb in sorted(last.items()))
            print(f'soak: {trials}/{args.trials} trials, {wall:.0f} s, '
                  f'{trials / max(wall, 1e-9):.1f} trials/s; RSS MiB: {mem}', flush=True)

    print(f'soak: {args.trials} trials (robot protocol, no_elation, young robot throughout, '
          f'{epochs} epochs x {args.trials_per_epoch}) in ROS_DOMAIN_ID={domain}, '
          f'RSS every {args.interval:g} s, into {args.out / spec.name}', flush=True)
    sampler.start()
    try:
        folder = run_one(spec, progress=progress)
    except (RunFailed, DomainBusy) as exc:
        print(f'soak: the run failed: {exc}', file=sys.stderr)
        return None
    finally:
        sampler.stop()
    return folder, sampler, t0


def _memory(args, sampler) -> int:
    """Print the RSS table; 1 when a node grew beyond its bound or no sample was usable."""
    code = 0
    processes = 1 if args.compose else len(GRAPH_EXECUTABLES)
    table = memory_table(sampler.samples, args.warmup, processes)
    second = memory_table(sampler.samples, args.trials // 2, processes)
    print(f'\nRSS (MiB), {len(sampler.samples)} samples every {args.interval:g} s; start = the '
          f'first sample at or after {args.warmup} trials; bound {args.bound_mib:g} MiB per '
          '1,000 trials for each node'
          + (f', {args.bound_mib * len(GRAPH_EXECUTABLES):g} for the container of '
             f'{len(GRAPH_EXECUTABLES)}:'
             if args.compose else ' process:'))
    print(f'{"process":<28} {"start":>8} {"end":>8} {"peak":>8} {"per 1000 trials":>16} '
          f'{"2nd half":>9}')
    if not table:
        print('  no sample after the warm-up with every node alive.')
        code = 1
    for proc, (start, t_start, end, t_end, peak) in sorted(table.items()):
        span = max(t_end - t_start, 1)
        growth = (end - start) / 1024 / span * 1000
        # a container hosts every node: the bound of each, together
        bound = args.bound_mib * (len(GRAPH_EXECUTABLES) if proc == CONTAINER else 1)
        over = proc != LAUNCHER and growth > bound
        code = code or int(over)
        late = second.get(proc)
        late = '' if late is None else \
            f'{(late[2] - late[0]) / 1024 / max(late[3] - late[1], 1) * 1000:+9.3f}'
        print(f'{proc:<28} {start / 1024:8.1f} {end / 1024:8.1f} {peak / 1024:8.1f} '
              f'{growth:+16.3f} {late:>9}{"  OVER THE BOUND" if over else ""}')
    if table:
        (_, t_start, _, t_end, _) = next(iter(table.values()))
        print(f'(start at {t_start} trials, end at {t_end}; "2nd half": the growth from '
              f'{args.trials // 2} trials on; the launcher keeps every trial of the run for its '
              'summary, so it grows by design and is not bounded)')

    return code


def _messages(args, folder) -> tuple:
    """Print each node's published counts against the bag; (exit code, lossy topics)."""
    code = 0
    from neony_ros.bag import BagReader
    from neony_ros.ros.counting import parse_published

    published, silent = {}, []
    for node in [CONTAINER_LOG] if args.compose else [node_of(e) for e in GRAPH_EXECUTABLES]:
        log = folder / 'logs' / f'{node}.log'
        counts = parse_published(log.read_text(errors='replace')) if log.exists() else None
        if counts is None:
            silent.append(node)
        else:
            published[node] = counts
    with BagReader(folder / 'bag') as bag:
        bag_counts = {t: info.message_count for t, info in bag.topics.items()}
        complete = bag.complete
    print('\nmessages: what each node says it published against the bag (bag '
          f'{"finalised" if complete else "NOT finalised"}); lossless = events and trace QoS:')
    print(f'{"topic":<28} {"qos":<8} {"published":>10} {"in bag":>10}')
    lost = 0
    for topic, kind, n_pub, n_bag, checked, ok in compare_counts(published, bag_counts):
        mark = '' if not checked else ('  ok' if ok else f'  LOST {n_pub - n_bag}')
        print(f'{topic:<28} {kind:<8} {n_pub:>10} {n_bag:>10}{mark}')
        lost += 0 if ok else 1
    if silent:
        print(f'no published counts from: {", ".join(silent)} (killed at the stop?)')
        code = 1
    if lost or not complete:
        code = 1
    return code, lost


def main(argv=None) -> int:
    """Console entry: run the soak, print the figures, exit 1 when a bound is broken."""
    args = _parse(argv)
    ran = _run(args)
    if ran is None:
        return 1
    folder, sampler, t0 = ran
    write_samples(sampler.samples, folder / 'rss.csv')
    summary = json.loads((folder / 'summary.json').read_text())
    wall_s = summary.get('experiment_wall_time_s') or (time.monotonic() - t0)
    trials = int(summary.get('trials') or 0)
    print(f'\nsoak: {datetime.now():%Y-%m-%d %H:%M}, {platform.node()}, {os.cpu_count()} CPUs, '
          f'load average {os.getloadavg()[0]:.1f}')
    print(f'trials done: {trials} of {args.trials} in {wall_s:.0f} s of experiment wall time '
          f'({trials / wall_s:.2f} trials/s); whole run {summary.get("wall_time_s")} s; '
          f'sim time {summary.get("sim_time_s")} s')
    code = int(trials != args.trials)
    code = _memory(args, sampler) or code
    messages_code, lost = _messages(args, folder)
    code = code or messages_code
    print(f'\nsoak: {"PASS" if code == 0 else "FAIL"}: {trials} trials, '
          f'{"no" if not lost else lost} lossless topic(s) with a difference.')
    return code


if __name__ == '__main__':
    raise SystemExit(main())
