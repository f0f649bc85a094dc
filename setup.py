"""ament_python package setup: installs executables where `ros2 run` looks for them."""

from glob import glob
from pathlib import Path
import re
import runpy

from setuptools import find_packages, setup

PACKAGE = 'neony_ros'
HERE = Path(__file__).resolve().parent


def pins(filename: str) -> dict:
    """Return {distribution: 'name==version'} of a requirements file (its own lines only)."""
    found = {}
    for line in (HERE / filename).read_text().splitlines():
        line = line.split('#', 1)[0].strip()
        if line and not line.startswith('-'):
            found[re.split(r'[\[=<>~ ]', line, maxsplit=1)[0].lower()] = line
    return found


RUN = pins('requirements.txt')
TEST = pins('requirements-test.txt')
# The ROS 2 wheels are PyPI's way to a Jazzy rclpy; a colcon build uses the system's (package.xml).
# wheel only builds the editable install.
INSTALL_REQUIRES = [pin for name, pin in RUN.items()
                    if not name.startswith('ros-jazzy-') and name != 'wheel']
EXTRAS = {'gym': [TEST['gymnasium']], 'ray': [TEST['ray']], 'analysis': [TEST['pandas']],
          'test': [pin for name, pin in TEST.items() if name not in ('gymnasium', 'ray',
                                                                     'pandas')]}

# Node executables: the names are part of the public interface (`ros2 run neony_ros <exe>`),
# listed once in neony_ros/config/registry.py (read as a file: setup.py does not import the
# package).
REGISTRY = runpy.run_path(str(HERE / PACKAGE / 'config' / 'registry.py'))['NODES']
NODES = {node.executable: f'{node.module}:main' for node in REGISTRY}

TOOLS = {
    'neony_launch': 'neony_ros.launch:main',
    'neony_render': 'neony_ros.physics.render:main',
    'neony_report': 'neony_ros.analysis.report:main',
    'neony_bag': 'neony_ros.bag_verbs:main',
    'neony_container': 'neony_ros.launch.container:main',
}

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={PACKAGE: ['physics/models/*.xml', 'dds/*.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', glob('config/*.yaml')),
        (f'share/{PACKAGE}/models', glob(f'{PACKAGE}/physics/models/*.xml')),
    ],
    # Pinned as in requirements.txt; `pip install .[gym]` (the Gymnasium env neony_ros.gym),
    # `.[ray]` (neony_launch --engine ray), `.[analysis]` (pandas DataFrames of run folders,
    # neony_ros.analysis.frames), `.[test]` (the suite's tools): requirements-test.txt.
    install_requires=INSTALL_REQUIRES,
    extras_require=EXTRAS,
    zip_safe=True,
    maintainer='neony_ros developers',
    maintainer_email='neony@example.com',
    description='Simulated infant humanoid reproducing the "Trying anyways" elation model.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [f'{name} = {target}' for name, target in {**NODES, **TOOLS}.items()],
    },
)
