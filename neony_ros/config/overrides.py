"""A run set's parameters: ``--set NODE.PARAM=V`` overrides, ``--sweep NODE.PARAM=V1,V2`` grids.

Both are checked here, before any node starts, against the same typed specs the nodes declare
(:mod:`neony_ros.params`, the table of :mod:`neony_ros.config.registry`), with the nodes' own
sentences: a misspelt node or parameter, a value of the wrong type or out of range is one
sentence naming the flag, not a node dying seconds later in one run of many. Plain Python (no
rclpy), so it is tested on its own.

A grid is the product of every ``--sweep``'s values in the order given; a grid point is a dict
``{'node.param': value}`` in that order (plain data: it travels in a RunSpec and summary.json).
Its label names each swept parameter (``tau_min=0.5,tau_gain=10``; ``node.param`` only where
two nodes share the name) and goes into the run's folder name, so each grid point's runs sit
side by side and read like the command line.
"""

import itertools
import re
from typing import Any, Dict, List, Sequence, Tuple

import yaml

from neony_ros import params
from neony_ros.config.registry import node_parameters

# Parameters the launcher sets itself for every run from its own options: a sweep over them
# would contradict the run's name (condition, seed) or its progress (epochs).
LAUNCHER_OWNED = {
    'seed': '--seeds and --seed0',
    'use_sim_time': 'the launcher (every node but the sim follows /clock)',
    'experimenter.protocol': '--protocol',
    'experimenter.condition': '--condition',
    'experimenter.group': '--group',
    'experimenter.epochs': '--epochs',
    'experimenter.infant_repetitions': '--epochs',
    'recorder.output': '--out',
}


#: The launcher's option of each experimenter parameter that decides a driven parameter
#: (:data:`neony_ros.model.protocol.DRIVEN`).
_DECIDED_BY = {'onset_epoch': '--onset-epoch', 'condition': '--condition',
               'elation_from_epoch': '--elation-from-epoch', 'group': '--group',
               'infant_interest': '--set experimenter.infant_interest',
               'infant_history': '--set experimenter.infant_history'}


def refuse_run_owned(protocol: str, keys: Sequence[str], flag: str, runs: bool = True) -> None:
    """ValueError (one sentence) for the first ``node.param`` of ``keys`` that a run sets itself.

    A run's launcher sets :data:`LAUNCHER_OWNED` from its options, and the experimenter sets
    the parameters its protocol drives (:data:`neony_ros.model.protocol.DRIVEN`, e.g. the
    affect node's ``elation_mode`` from the condition, every run): a value given with
    ``--set`` or ``--sweep`` would be overwritten, and the run would not be what its
    parameters say. ``runs`` False: the launcher's supervision of a graph with the
    experimenter (no run options; only what the experimenter drives is refused, and its own
    parameters are named as ``--set experimenter.NAME``).
    """
    from neony_ros.model.protocol import DRIVEN
    for key in keys:
        owner = LAUNCHER_OWNED.get(key) or LAUNCHER_OWNED.get(key.split('.', 1)[1])
        if owner and runs:
            raise ValueError(f'{flag} {key}: {key} is set by {owner} for each run; give it '
                             f'there, not with {flag}.')
        deciders = DRIVEN.get(protocol, {}).get(key)
        if deciders:
            options = ', '.join(_DECIDED_BY[d] if runs else f'--set experimenter.{d}'
                                for d in deciders)
            raise ValueError(
                f'{flag} {key}: the experimenter sets {key} during every {protocol}-protocol '
                f'run from experimenter.{" and experimenter.".join(deciders)}, so this value '
                f'would be overwritten; choose it with {options} instead.')


def _split(item: str, flag: str, example: str) -> Tuple[str, str, str]:
    key, sep, value = item.partition('=')
    node, dot, name = key.strip().partition('.')
    if not sep or not dot or not node or not name:
        raise ValueError(f"{flag} wants NODE.PARAM={example}, got '{item}'.")
    return node, name, value


def check(node: str, name: str, value: Any, flag: str, item: str) -> Any:
    """Return ``value`` as the node reads it; ValueError (one sentence) if it is not allowed.

    The node reads it the same way (``1`` is ``1.0`` for a float, YAML's ``on`` a word), so
    the params file and the folder name say what the node will use.
    """
    table = node_parameters()
    if node not in table:
        raise ValueError(f"{flag} {item}: '{node}' is not a node of the graph; nodes: "
                         f"{', '.join(table)}.")
    if name not in table[node]:
        raise ValueError(f"{flag} {item}: node '{node}' has no parameter '{name}'; its "
                         f"parameters are {', '.join(sorted(table[node]))}.")
    default, spec = table[node][name]
    value = params.coerce(value, default, spec)
    why = params.check_value(name, value, default, spec)
    if why:
        raise ValueError(f'{flag} {item}: {why}')
    return list(value) if isinstance(value, tuple) else value


def parse_set(items: Sequence[str]) -> Dict[str, dict]:
    """``--set node.param=value`` (a YAML value) into ``{node: {param: value}}``, each checked."""
    out: Dict[str, dict] = {}
    for item in items:
        node, name, text = _split(item, '--set', 'VALUE (e.g. decision.tau_min=0.5)')
        out.setdefault(node, {})[name] = check(node, name, _yaml(text, '--set', item), '--set',
                                               item)
    return out


def _yaml(text: str, flag: str, item: str) -> Any:
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"{flag} {item}: '{text}' is not a YAML value "
                         f'({str(exc).splitlines()[0]}).') from None


def parse_sweeps(items: Sequence[str], fixed: Dict[str, dict] = None) -> List[tuple]:
    """``--sweep node.param=v1,v2,...`` into ``[(node, param, [values])]`` in the order given.

    The values are one YAML flow list (``0.5,1.0``; a list-valued parameter's values are
    lists: ``[0.1,0.2],[0.1,0.3]``), each typed and checked as ``--set`` would. ``fixed`` is
    the ``--set`` overrides: a parameter both fixed and swept is refused.
    """
    fixed = fixed or {}
    sweeps, seen = [], set()
    for item in items:
        node, name, text = _split(item, '--sweep', 'V1,V2,... (e.g. decision.tau_min=0.5,1.0)')
        if not text.strip() or re.search(r'(^|,)\s*(,|$)', text):
            raise ValueError(f'--sweep {item}: a value is empty; give the values as '
                             'V1,V2,... with none left out.')
        values = [check(node, name, value, '--sweep', item)
                  for value in _yaml(f'[{text}]', '--sweep', item)]
        key = f'{node}.{name}'
        owner = LAUNCHER_OWNED.get(key) or LAUNCHER_OWNED.get(name)
        if owner:
            raise ValueError(f'--sweep {item}: {key} is set by {owner} for each run; sweep '
                             'it there, not with --sweep.')
        if key in seen:
            raise ValueError(f'--sweep {item}: {key} is swept twice; give all its values in '
                             'one --sweep.')
        if name in fixed.get(node, {}):
            raise ValueError(f'--sweep {item}: {key} is also fixed by --set; give it with '
                             'one of the two.')
        labels = [format_value(v) for v in values]
        twice = sorted({v for v in labels if labels.count(v) > 1})
        if twice:
            raise ValueError(f'--sweep {item}: the value {twice[0]} is given twice; give each '
                             'value once.')
        seen.add(key)
        sweeps.append((node, name, values))
    return sweeps


def grid_points(sweeps: Sequence[tuple]) -> List[Dict[str, Any]]:
    """Return every grid point of the sweeps (their product; the first sweep varies slowest)."""
    axes = [[(f'{node}.{name}', value) for value in values] for node, name, values in sweeps]
    return [dict(point) for point in itertools.product(*axes)] if axes else []


def format_value(value: Any) -> str:
    """Return a value as it reads in a folder name: ``0.5``, ``10``, ``on``, ``0.1_0.2``.

    Only letters, digits and ``.+-`` remain (a topic's ``/`` would make a subfolder).
    """
    if isinstance(value, (list, tuple)):
        return '_'.join(format_value(v) for v in value) or 'empty'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))  # tau_gain=10, not 10.0
    text = str(value)
    return re.sub(r'[^A-Za-z0-9.+-]+', '_', text).strip('_') or 'empty'


def point_label(point: Dict[str, Any]) -> str:
    """Return a grid point's label: ``tau_min=0.5,tau_gain=10`` (``node.param`` if shared)."""
    names = [key.split('.', 1)[1] for key in point]
    return ','.join(f'{key if names.count(key.split(".", 1)[1]) > 1 else key.split(".", 1)[1]}'
                    f'={format_value(value)}' for key, value in point.items())


def point_overrides(point: Dict[str, Any]) -> Dict[str, dict]:
    """Return a grid point as ``{node: {param: value}}`` (the shape of ``--set``)."""
    out: Dict[str, dict] = {}
    for key, value in point.items():
        node, name = key.split('.', 1)
        out.setdefault(node, {})[name] = value
    return out
