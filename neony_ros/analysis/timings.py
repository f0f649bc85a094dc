"""Where a study's wall time went: its steps, its runs by kind, start-up, physics, report.

Two commands, as ``make paper`` uses them:

``python -m neony_ros.analysis.timings stage --log FILE --name NAME -- COMMAND...`` runs
COMMAND, appends one JSON line to FILE (the step's name, its start, its wall time and its exit
code) and exits with COMMAND's code.

``python -m neony_ros.analysis.timings report --log FILE [--title T] [--steps PREFIX] ROOT``
prints where the time went: each step's wall time and share (they ran one after the other, so
they add up to the study's time), then every run under ROOT (each ``summary.json`` a launcher
wrote) by kind, in run-seconds (runs at once under ``--jobs`` each count their own time): how
many, their summed wall time, its parts before the first trial (start-up: processes, discovery,
the experimenter waiting for its peers), the experiment, and after it (stopping the nodes,
finishing the bag, its run.json), and its physics: the runs' physics steps (sim time over the
timestep) at the speed of raw ``mj_step`` on the robot model measured by this command, on this
machine, now (so a loaded machine shows it as loaded as the runs were, or not).
"""

import argparse
import json
import math
from pathlib import Path
import subprocess
import sys
import time

from neony_ros.config.files import given, read_params_file
from neony_ros.config.registry import parameter_default

#: Physics steps timed to price a step (about a quarter of a second of mj_step).
PRICE_STEPS = 20_000


def run_stage(log: Path, name: str, command: list) -> int:
    """Run ``command``; append its step's line to ``log``; return its exit code."""
    start = time.time()
    t0 = time.monotonic()
    code = subprocess.call(command)
    line = {'stage': name, 'start': round(start, 3), 'wall_s': round(time.monotonic() - t0, 3),
            'rc': code}
    log.parent.mkdir(parents=True, exist_ok=True)
    with open(log, 'a') as f:
        f.write(json.dumps(line) + '\n')
    return code


def read_stages(log: Path) -> list:
    """Return the steps a log holds, in the order they ran ([] when there is no log)."""
    if not log.is_file():
        return []
    return [json.loads(line) for line in log.read_text().splitlines() if line.strip()]


def kind_of(summary: dict) -> str:
    """Name a run's kind: its protocol and condition, 'from epoch N', 'grid' for a sweep."""
    spec = summary.get('spec') or {}
    if summary.get('protocol') == 'infant':
        kind = 'infant'
    else:
        kind = f'robot {summary.get("condition")}'
        start = (spec.get('experimenter') or {}).get('elation_from_epoch')
        if start:
            kind += f' from epoch {start}'
    return kind + (' (grid)' if summary.get('grid') else '')


def _timestep_s(folder: Path) -> float:
    """Return the sim's timestep in a run: its params.yaml's, else the default."""
    try:
        value = given(read_params_file(folder / 'params.yaml'), 'sim').get('timestep_s')
    except Exception:  # no params file, or not one: the default timestep
        value = None
    return float(value or parameter_default('sim', 'timestep_s'))


def read_runs(root: Path) -> list:
    """One row per run under ``root`` (every summary.json a launcher wrote), sorted."""
    rows = []
    for path in sorted(root.rglob('summary.json')):
        try:
            s = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        if 'wall_time_s' not in s:  # a run cut short before its summary was whole
            continue
        wall = float(s.get('wall_time_s') or 0.0)
        startup = float(s.get('startup_s') or 0.0)
        experiment = float(s.get('experiment_wall_time_s') or 0.0)
        sim_s = float(s.get('sim_time_s') or 0.0)
        rows.append({'kind': kind_of(s), 'finished': bool(s.get('finished')), 'wall_s': wall,
                     'startup_s': startup, 'experiment_s': experiment,
                     'after_s': max(0.0, wall - startup - experiment),
                     'steps': round(sim_s / _timestep_s(path.parent))})
    return rows


def step_price_s(steps: int = PRICE_STEPS) -> float:
    """Wall seconds of one raw mj_step on the robot model walking its gait, measured now."""
    from neony_ros.physics.robot import raw_steps_s
    raw_steps_s(1000)  # warm: the model loaded, the caches filled
    return raw_steps_s(steps) / steps


def by_kind(rows: list, price_s: float) -> list:
    """Sum the runs' rows per kind (largest summed wall time first), with their physics."""
    kinds: dict = {}
    for r in rows:
        k = kinds.setdefault(r['kind'], {'kind': r['kind'], 'runs': 0, 'unfinished': 0,
                                         'wall_s': 0.0, 'startup_s': 0.0, 'experiment_s': 0.0,
                                         'after_s': 0.0, 'steps': 0})
        k['runs'] += 1
        k['unfinished'] += not r['finished']
        for key in ('wall_s', 'startup_s', 'experiment_s', 'after_s', 'steps'):
            k[key] += r[key]
    for k in kinds.values():
        k['physics_s'] = k['steps'] * price_s
    return sorted(kinds.values(), key=lambda k: -k['wall_s'])


def _share(part: float, whole: float) -> str:
    return f'{100 * part / whole:5.1f} %' if whole > 0 else '    - '


def report_lines(stages: list, rows: list, price_s: float, title: str) -> list:
    """Return the breakdown's lines (see the module's docstring)."""
    total = sum(s['wall_s'] for s in stages)
    lines = [f'\n{title}: where the time went ({total:.0f} s = {total / 60:.1f} min over '
             f'{len(stages)} steps, {len(rows)} runs)']
    lines.append(f'  {"step":<34} {"wall s":>8} {"share":>7}')
    for s in stages:
        failed = '' if s.get('rc', 0) == 0 else f'  (exit {s["rc"]})'
        lines.append(f'  {s["stage"]:<34} {s["wall_s"]:8.1f} {_share(s["wall_s"], total)}'
                     f'{failed}')
    kinds = by_kind(rows, price_s)
    run_s = sum(k['wall_s'] for k in kinds)
    lines.append(f'\n  runs by kind, in run-seconds (runs at once each count theirs): '
                 f'{run_s:.0f} s in all')
    lines.append(f'  {"kind":<30} {"runs":>5} {"run s":>8} {"mean s":>7} {"start-up":>9} '
                 f'{"experiment":>11} {"after":>7} {"physics":>8}')
    for k in kinds:
        runs = f'{k["runs"]}' + (f' ({k["unfinished"]} unfinished)' if k['unfinished'] else '')
        lines.append(f'  {k["kind"]:<30} {runs:>5} {k["wall_s"]:8.1f} '
                     f'{k["wall_s"] / k["runs"]:7.2f} {k["startup_s"]:9.1f} '
                     f'{k["experiment_s"]:11.1f} {k["after_s"]:7.1f} {k["physics_s"]:8.1f}')
    if run_s > 0:
        parts = {name: sum(k[key] for k in kinds) for name, key in (
            ('start-up (before the first trial)', 'startup_s'),
            ('the experiments', 'experiment_s'),
            ('after the experiments (stop, bag, run.json)', 'after_s'))}
        for name, secs in parts.items():
            lines.append(f'  {name:<46} {secs:8.1f} s {_share(secs, run_s)} of run-seconds')
        physics = sum(k['physics_s'] for k in kinds)
        experiment = parts['the experiments']
        lines.append(f'  {"physics (raw mj_step, within the experiments)":<46} {physics:8.1f} s '
                     f'{_share(physics, run_s)} of run-seconds, {_share(physics, experiment)} '
                     "of the experiments'")
        lines.append(f'  (physics: {sum(k["steps"] for k in kinds):,} steps at '
                     f'{price_s * 1e6:.1f} us a raw mj_step, measured now)')
    launched = sum(s['wall_s'] for s in stages if 'report' not in s['stage'])
    if launched > 0 and run_s > 0:
        lines.append(f'  run-seconds / the wall time of the steps that ran them: '
                     f"{run_s / launched:.2f} (the runs at once, less the launchers' own "
                     'time)')
    reports = [s for s in stages if 'report' in s['stage']]
    if reports:
        secs = sum(s['wall_s'] for s in reports)
        lines.append(f'  reports: {secs:.1f} s over {len(reports)} step(s), '
                     f'{_share(secs, total).strip()} of the wall time')
    return lines


def main(argv=None) -> int:
    """``stage`` runs a step and logs its time; ``report`` prints where the time went."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest='verb', required=True)
    st = sub.add_parser('stage', help='run one step of a study and log its wall time')
    st.add_argument('--log', type=Path, required=True, help='the JSON-lines log to append to')
    st.add_argument('--name', required=True, help="the step's name in the table")
    st.add_argument('command', nargs=argparse.REMAINDER, help='-- then the command')
    rp = sub.add_parser('report', help='print where the time of the logged steps went')
    rp.add_argument('--log', type=Path, required=True)
    rp.add_argument('--title', default='the study')
    rp.add_argument('--steps', default='', metavar='PREFIX',
                    help='only the logged steps whose name starts with PREFIX')
    rp.add_argument('root', type=Path, help='the folder holding the runs (searched deep)')
    a = p.parse_args(argv)
    if a.verb == 'stage':
        command = a.command[1:] if a.command[:1] == ['--'] else a.command
        if not command:
            p.error('stage needs a command after --.')
        return run_stage(a.log, a.name, command)
    stages = [s for s in read_stages(a.log) if s['stage'].startswith(a.steps)]
    rows = read_runs(a.root)
    if not stages and not rows:
        print(f'error: neither steps in {a.log} nor runs under {a.root}.', file=sys.stderr)
        return 2
    price = step_price_s() if any(r['steps'] for r in rows) else math.nan
    print('\n'.join(report_lines(stages, rows, price, a.title)), flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
