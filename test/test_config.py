"""config/neony.yaml mirrors the typed defaults; parameter specs refuse bad values clearly."""

import os

import pytest
import yaml

from harness import CONFIG, REPO
from neony_ros import params
from neony_ros.bag.config import PlayerConfig, RecorderConfig
from neony_ros.model.affect import AffectConfig
from neony_ros.model.decision import DecisionConfig
from neony_ros.model.reaching import ReachingConfig
from neony_ros.model.walking import WalkingConfig
from neony_ros.physics.config import SimConfig

NODES = {'affect': AffectConfig, 'decision': DecisionConfig, 'sim': SimConfig,
         'walking': WalkingConfig, 'reaching': ReachingConfig, 'recorder': RecorderConfig,
         'player': PlayerConfig}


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


def test_the_readme_documents_every_parameter_of_every_node():
    with open(os.path.join(REPO, 'README.md')) as f:
        readme = f.read()
    missing = [f'{node}.{name}' for node, cls in NODES.items() for name in params.specs(cls)
               if f'`{name}`' not in readme]
    assert not missing, missing
