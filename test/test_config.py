"""config/neony.yaml mirrors the typed defaults; parameter specs refuse bad values clearly."""

import os
import re

import pytest
import yaml

from harness import CONFIG, REPO
from neony_ros import params
from neony_ros.bag.config import PlayerConfig, RecorderConfig, ViewerConfig
from neony_ros.model.affect import AffectConfig
from neony_ros.model.decision import DecisionConfig
from neony_ros.model.reaching import ReachingConfig
from neony_ros.model.walking import WalkingConfig
from neony_ros.physics.config import SimConfig

NODES = {'affect': AffectConfig, 'decision': DecisionConfig, 'sim': SimConfig,
         'walking': WalkingConfig, 'reaching': ReachingConfig, 'recorder': RecorderConfig,
         'player': PlayerConfig, 'viewer': ViewerConfig}


def test_yaml_mirrors_the_typed_defaults():
    with open(CONFIG) as f:
        data = yaml.safe_load(f)
    for node, cls in NODES.items():
        assert data[node]['ros__parameters'] == params.defaults(cls), node


@pytest.mark.parametrize('cls', NODES.values())
def test_every_parameter_has_a_description_and_a_stated_range(cls):
    for name, (_, spec) in params.specs(cls).items():
        assert len(spec.description) > 10, name
        assert spec.allowed() != 'any value of the declared type' or isinstance(
            params.specs(cls)[name][0], bool), name


@pytest.mark.parametrize('values, fragment', [
    ({'tau_min': 0.0}, "parameter 'tau_min' is 0.0, below 0.001"),
    ({'learning_rate': 'fast'}, "parameter 'learning_rate' must be a number"),
    ({'distance_bin_edges_m': [0.1, 0.3, 0.2, 0.4, 0.5]}, 'not strictly increasing'),
    ({'distance_bin_edges_m': [0.1, 0.2]}, 'has 2 elements'),
    ({'seed': -1}, "parameter 'seed' is -1, below 0"),
    ({'tau_mni': 1.0}, 'unknown parameter(s) tau_mni'),
])
def test_bad_values_are_refused_with_one_sentence(values, fragment):
    with pytest.raises(ValueError) as info:
        params.build(DecisionConfig, values)
    assert fragment in str(info.value)
    assert 'allowed' in str(info.value) or 'known' in str(info.value)


def test_elation_mode_must_be_a_known_mode():
    with pytest.raises(ValueError, match="one of 'off', 'on', 'dynamic'"):
        params.build(AffectConfig, {'elation_mode': 'sometimes'})


def documented_parameter_tables() -> dict:
    """Return ``{node: {parameter: documented default (text)}}`` from docs/nodes.md's tables.

    A node's section starts at its heading (``## sim_node (node `sim`)``) and ends at the next
    heading of its level; a row of its ``| parameter | default | ...`` table names one
    parameter or several (then the default cell lists as many values, comma-separated, or
    points at ``config/neony.yaml``). The tables are generated from the specs
    (``neony_ros.config.docs``); this reads them as a reader does.
    """
    with open(os.path.join(REPO, 'docs', 'nodes.md')) as f:
        lines = f.read().splitlines()
    tables, node, in_table = {}, None, False
    for line in lines:
        heading = re.match(r'^##\s+\S+\s+\(node `(\w+)`\)', line)
        if heading or line.startswith('## '):
            node, in_table = (heading.group(1) if heading else None), False
            continue
        cells = [c.strip() for c in line.strip().strip('|').split('|')] if line.startswith(
            '|') else None
        if not cells:
            in_table = False
        elif cells[:2] == ['parameter', 'default']:
            in_table = True
        elif in_table and node and not set(cells[0]) <= set('-'):
            names = re.findall(r'`(\w+)`', cells[0])
            values = [cells[1]] if len(names) == 1 else (
                [cells[1]] * len(names) if 'config/neony.yaml' in cells[1]
                else _split_top_level(cells[1]))
            assert len(values) == len(names), line
            tables.setdefault(node, {}).update(zip(names, values))
    return tables


def _split_top_level(text: str) -> list:
    """Split ``a, [b, c], d`` at the commas outside brackets."""
    parts, depth, current = [], 0, ''
    for ch in text:
        depth += ch == '['
        depth -= ch == ']'
        if ch == ',' and depth == 0:
            parts.append(current.strip())
            current = ''
        else:
            current += ch
    return parts + [current.strip()]


def _documented(text: str):
    text = text.strip().strip('`')
    if text in ('true', 'false'):
        return text == 'true'
    if text == "''":
        return ''
    if text.startswith('['):
        items = [v for v in _split_top_level(text[1:-1]) if v]
        return tuple(_documented(v) for v in items)
    try:
        return float(text)
    except ValueError:
        return text


def test_docs_nodes_md_documents_every_parameter_of_every_node_with_its_default():
    tables = documented_parameter_tables()
    missing, wrong = [], []
    for node, cls in NODES.items():
        documented = tables.get(node, {})
        for name, (default, _) in params.specs(cls).items():
            if name not in documented:
                missing.append(f'{node}.{name}')
                continue
            text = documented[name]
            if 'config/neony.yaml' in text:  # a vector shown in the mirrored YAML file
                continue
            value = _documented(text)
            same = (value == pytest.approx(tuple(float(d) for d in default))
                    if isinstance(default, tuple) and all(isinstance(d, (int, float))
                                                          for d in default) else
                    value is default if isinstance(default, bool) else
                    value == pytest.approx(float(default))
                    if isinstance(default, (int, float)) else value == default)
            if not same:
                wrong.append(f'{node}.{name}: docs/nodes.md {text}, code {default!r}')
    assert not missing, missing
    assert not wrong, wrong


def test_the_names_a_node_is_given_are_told_apart_by_section(tmp_path):
    from neony_ros.ros.parameters import addressed_names
    f = tmp_path / 'p.yaml'
    f.write_text(yaml.safe_dump({
        '/**': {'ros__parameters': {'use_sim_time': True, 'seed': 3}},
        '/*/decision': {'ros__parameters': {'shared_deep': 1}},
        '/**/decision': {'ros__parameters': {'shared_any_ns': 1}},
        'decision': {'ros__parameters': {'tau_min': 2.0, 'nested': {'a': 1}}},
        '/affect': {'ros__parameters': {'leak_rate': 1.0}},
    }))
    args = ['prog', '--ros-args', '--params-file', str(f), '-p', 'decision:tau_gain:=3.0',
            '-p', 'affect:drop:=0.1', '-p', 'everyone:=1', '--', '-p', 'not_ros:=1']
    own, shared = addressed_names('/decision', args)
    assert own == {'tau_min', 'nested.a', 'tau_gain', 'everyone'}
    assert shared == {'use_sim_time', 'seed', 'shared_any_ns'}  # /*/decision needs a namespace
    own, shared = addressed_names('/lab/decision', args)  # 'decision' means '/decision'
    assert own == {'everyone'}
    assert shared == {'use_sim_time', 'seed', 'shared_deep', 'shared_any_ns'}
