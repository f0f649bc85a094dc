"""Every package the code imports is declared where a user's install reads it.

A green suite on a machine with hand-installed packages can hide a missing declaration: here
the imports of ``neony_ros`` are read from the source and checked against requirements.txt
(what ``make run`` installs), requirements-test.txt (extras and tools), setup.py and
package.xml (a colcon build's ROS dependencies).
"""

import ast
from importlib import metadata
from pathlib import Path
import re
import runpy
import sys
import xml.etree.ElementTree as ET

import setuptools

REPO = Path(__file__).resolve().parents[1]
# Imported only by an optional extra or a benchmark: may come from requirements-test.txt.
OPTIONAL_PARTS = ('neony_ros/gym/', 'neony_ros/bench/', 'neony_ros/launch/ray_engine.py',
                  'neony_ros/experiments/gym_baselines.py',
                  'neony_ros/experiments/practice_curves.py', 'neony_ros/analysis/frames.py')


def imported_modules() -> dict:
    """Return {top-level module: files importing it} of the third-party imports in neony_ros."""
    found = {}
    for path in (REPO / 'neony_ros').rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                tops = [a.name.split('.')[0] for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                tops = [node.module.split('.')[0]]
            else:
                continue
            for top in tops:
                if top not in sys.stdlib_module_names and top not in ('neony_ros', '__future__'):
                    found.setdefault(top, set()).add(str(path.relative_to(REPO)))
    return found


def pinned(filename: str) -> set:
    names = set()
    for line in (REPO / filename).read_text().splitlines():
        line = line.split('#', 1)[0].strip()
        if line and not line.startswith('-'):
            names.add(re.split(r'[\[=<>~ ]', line, maxsplit=1)[0].lower())
    return names


def ros_dependencies() -> set:
    root = ET.parse(REPO / 'package.xml').getroot()
    return {e.text.strip() for e in root if e.tag in ('exec_depend', 'depend')}


def test_every_third_party_import_is_pinned_for_the_part_that_needs_it():
    run, everything = pinned('requirements.txt'), pinned('requirements-test.txt')
    everything |= run
    distributions = metadata.packages_distributions()
    missing = []
    for module, files in imported_modules().items():
        dists = {d.lower() for d in distributions.get(module, [])}
        if any(d.startswith('ros-') for d in dists):
            continue  # a ROS package: package.xml, next test
        required = everything if all(f.startswith(OPTIONAL_PARTS) for f in files) else run
        if not dists & required:
            missing.append(f'{module} ({", ".join(sorted(dists)) or "not installed"}; '
                           f'imported by {sorted(files)[0]})')
    assert not missing, missing


def test_every_ros_package_imported_is_an_exec_depend_of_package_xml():
    distributions = metadata.packages_distributions()
    ros = {m for m in imported_modules()
           if any(d.lower().startswith('ros-') for d in distributions.get(m, []))}
    assert {'rclpy', 'std_msgs', 'diagnostic_msgs'} <= ros, 'the import scan found too little'
    assert not ros - ros_dependencies(), sorted(ros - ros_dependencies())


def test_setup_py_declares_the_pins_of_the_requirements_files(monkeypatch):
    captured = {}
    monkeypatch.setattr(setuptools, 'setup', lambda **kw: captured.update(kw))
    runpy.run_path(str(REPO / 'setup.py'))
    declared = {re.split(r'[\[=]', r)[0].lower() for r in captured['install_requires']}
    run = {n for n in pinned('requirements.txt') if not n.startswith('ros-jazzy-')}
    assert declared == run - {'wheel'}
    assert captured['extras_require']['gym'] == ['gymnasium==1.4.0']
    assert captured['extras_require']['analysis'] == ['pandas==3.1.2']
    tools = {r.split('==')[0] for r in captured['extras_require']['test']}
    assert {'pytest', 'hypothesis'} <= tools
