"""``neony_launch --resume``: which runs of a set cut short are kept, and which run again.

A run is kept when its ``summary.json`` says it finished and its bag is the one the summary
describes (:func:`bag_files`: every file's name, size and SHA-256, recorded when the summary
was written); every other run of the set (unfinished, never started, its bag changed since)
runs again from scratch. A folder whose ``params.yaml`` differs from what the command would
give its run was made by another command: :func:`plan_resume` refuses the set in one sentence
(UsageError) before anything runs.
"""

from dataclasses import replace
import hashlib
import json
from pathlib import Path
from typing import List, Optional, Sequence, Tuple

import yaml

from neony_ros.launch.spec import effective_params, RunSpec
from neony_ros.params import UsageError

SUMMARY = 'summary.json'
#: What a run's params may differ in and still be the same run: where its bag is written (the
#: run's own folder, spelt as the --out that made it) and the viewer's port (chosen per run).
NOT_COMPARED = ('recorder.output', 'viewer.port')
_CHUNK = 1 << 20


def bag_files(bag_dir: Path) -> list:
    """Return ``[[name, size, sha256], ...]`` of the files of a bag folder, by name."""
    files = []
    for path in sorted(p for p in Path(bag_dir).iterdir() if p.is_file()):
        digest = hashlib.sha256()
        with open(path, 'rb') as stream:
            for block in iter(lambda: stream.read(_CHUNK), b''):
                digest.update(block)
        files.append([path.name, path.stat().st_size, digest.hexdigest()])
    return files


def why_not_kept(spec: RunSpec) -> Optional[str]:
    """Return why the run must run again (None: it finished and its bag is as it was left)."""
    folder = Path(spec.out) / spec.name
    if not folder.exists():
        return 'it has no folder yet'
    try:
        summary = json.loads((folder / SUMMARY).read_text())
    except FileNotFoundError:
        return f'it has no {SUMMARY} (it did not end)'
    except (OSError, ValueError):
        return f'its {SUMMARY} cannot be read'
    if not isinstance(summary, dict) or summary.get('finished') is not True:
        return f'its {SUMMARY} says it did not finish'
    if not spec.record:
        return None
    recorded = summary.get('bag_files')
    if not isinstance(recorded, list):
        return f'its {SUMMARY} describes no bag to check it against'
    bag = folder / 'bag'
    now = bag_files(bag) if bag.is_dir() else []
    if now != recorded:
        return f'its bag is not the one its {SUMMARY} describes ({_first_change(recorded, now)})'
    return None


def _first_change(recorded: list, now: list) -> str:
    was = {f[0]: f for f in recorded if isinstance(f, list) and f}
    have = {f[0]: f for f in now}
    for name in sorted(set(was) | set(have)):
        if name not in have:
            return f'{name} is missing'
        if name not in was:
            return f'{name} was added'
        if was[name] != have[name]:
            return (f'{name} has {have[name][1]} bytes, was {was[name][1]}'
                    if was[name][1:2] != have[name][1:2] else f'{name} has other bytes')
    return 'its files differ'


def _flat(params: dict) -> dict:
    """``{'node.param': value}`` of a params file's mapping (``ros__parameters`` of each node)."""
    flat = {}
    for node, section in (params or {}).items():
        values = section.get('ros__parameters', {}) if isinstance(section, dict) else {}
        for name, value in (values or {}).items():
            flat[f'{node}.{name}'] = value
    return flat


def params_differences(spec: RunSpec) -> List[str]:
    """Return how the run folder's params.yaml differs from what ``spec`` gives ([]: same).

    A folder without a params.yaml (or none at all) differs in nothing: nothing was made there.
    """
    path = Path(spec.out) / spec.name / 'params.yaml'
    if not path.is_file():
        return []
    try:
        there = _flat(yaml.safe_load(path.read_text()))
    except (OSError, yaml.YAMLError, AttributeError):
        return ['its params.yaml cannot be read']
    here = _flat(effective_params(spec, Path(spec.out) / spec.name / 'bag'))
    out = []
    for key in sorted(set(there) | set(here)):
        if key in NOT_COMPARED or there.get(key) == here.get(key):
            continue
        out.append(f'{key} is {_value(there, key)} there, {_value(here, key)} here')
    return out


def _value(params: dict, key: str) -> str:
    return repr(params[key]) if key in params else 'not set'


def plan_resume(specs: Sequence[RunSpec]) -> Tuple[List[RunSpec], List[Tuple[RunSpec, str]]]:
    """Split a set's specs into those kept and ``(spec, why)`` of those to run again.

    A run to run again replaces its folder (``force``). UsageError, one sentence, when a
    folder's run was made with other parameters than its spec gives.
    """
    for spec in specs:
        differences = params_differences(spec)
        if differences:
            more = f' and {len(differences) - 3} more' if len(differences) > 3 else ''
            raise UsageError(
                f'--resume: {Path(spec.out) / spec.name} was made with other parameters than '
                f'this command asks for ({"; ".join(differences[:3])}{more}); give the command '
                'that made it, or choose another --out (or --force to replace the runs).')
    kept, again = [], []
    for spec in specs:
        why = why_not_kept(spec)
        if why is None:
            kept.append(spec)
        else:
            again.append((replace(spec, force=True), why))
    return kept, again
