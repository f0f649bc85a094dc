"""ament_python package setup: installs executables where `ros2 run` looks for them."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'neony_ros'

# Node executables: the names are part of the public interface (`ros2 run neony_ros <exe>`).
NODES = {
    'affect_node': 'neony_ros.nodes.affect:main',
    'decision_node': 'neony_ros.nodes.decision:main',
    'sim_node': 'neony_ros.nodes.sim:main',
    'walking_node': 'neony_ros.nodes.walking:main',
    'reaching_node': 'neony_ros.nodes.reaching:main',
    'experimenter_node': 'neony_ros.nodes.experimenter:main',
    'recorder_node': 'neony_ros.nodes.recorder:main',
    'player_node': 'neony_ros.nodes.player:main',
    'viewer_node': 'neony_ros.nodes.viewer:main',
}

TOOLS = {
    'neony_launch': 'neony_ros.launch:main',
    'neony_render': 'neony_ros.physics.render:main',
    'neony_report': 'neony_ros.report:main',
    'neony_bag': 'neony_ros.bag.cli:main',
}

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={PACKAGE: ['physics/models/*.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', glob('config/*.yaml')),
        (f'share/{PACKAGE}/models', glob(f'{PACKAGE}/physics/models/*.xml')),
    ],
    # rosbags: neony_bag export / neony_report decode types that are not installed from the
    # bag's own definitions (pinned as in requirements.txt).
    # foxglove-sdk: viewer_node's Foxglove WebSocket server (one wheel, no dependencies; a
    # required dependency so that `neony_launch --view` works in every install).
    install_requires=['setuptools', 'numpy', 'pyyaml', 'rosbags==0.11.9',
                      'foxglove-sdk==0.30.3'],
    # `pip install .[ray]`: neony_launch --engine ray; `pip install .[gym]`: the Gymnasium env
    # neony_ros.gym (the default install stays without them).
    extras_require={'test': ['pytest', 'hypothesis', 'websockets'], 'ray': ['ray==2.61.0'],
                    'gym': ['gymnasium==1.4.0']},
    zip_safe=True,
    maintainer='neony_ros developers',
    maintainer_email='neony@example.com',
    description='Simulated infant humanoid reproducing the "Trying anyways" elation model.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [f'{name} = {target}' for name, target in {**NODES, **TOOLS}.items()],
    },
)
