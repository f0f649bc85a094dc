"""ROS 2 params files (``config/neony.yaml`` and its kind): read, check, address a section.

The form every node reads (``ros2 run ... --params-file``): a mapping of node names (or
``/**``) to a mapping holding ``ros__parameters``, itself a mapping of names to values. Every
reader of such a file goes through :func:`read_params_file`; every look-up of a node's values
through :func:`given` (read) or :func:`node_section` (write).
"""

from pathlib import Path

import yaml

from neony_ros.params import UsageError

#: The key of a node's values in its section (rcl's).
ROS_PARAMETERS = 'ros__parameters'
#: libyaml's safe loader where PyYAML has it: the same objects at about 10x the speed of the
#: pure-Python one (every node of a run and its launcher read the params file at start-up).
YAML_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


def read_params_file(path) -> dict:
    """Return a ROS 2 params file as a dict; UsageError with one sentence when it is not one.

    The form every node reads (``ros2 run ... --params-file``): a mapping of node names (or
    ``/**``) to a mapping holding ``ros__parameters``, itself a mapping of names to values.
    """
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise UsageError(f'params file {path} cannot be read ({exc.strerror or exc}).') from None
    try:
        try:
            base = yaml.load(text, Loader=YAML_LOADER)
        except yaml.YAMLError:  # parsed again: the pure-Python loader's error names the place
            base = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        where = getattr(exc, 'problem_mark', None)
        at = f' at line {where.line + 1}' if where is not None else ''
        raise UsageError(f'params file {path} is not YAML{at}.') from None
    if base is None:
        return {}
    if not isinstance(base, dict):
        raise UsageError(f'params file {path} must map node names to their sections, not be '
                         f'a {type(base).__name__}.')
    for node, section in base.items():
        if not isinstance(section, dict) or not isinstance(
                section.get(ROS_PARAMETERS, {}), dict):
            raise UsageError(f"params file {path}: the section of '{node}' must be a mapping "
                             "with a 'ros__parameters' mapping of parameter names to values.")
    return base


def given(params: dict, node: str) -> dict:
    """Return the values a params dict gives node ``node`` by its own name ({} for none)."""
    section = params.get(node) or {}
    return section.get(ROS_PARAMETERS) or {}


def node_section(params: dict, node: str) -> dict:
    """Return node ``node``'s values in a params dict to write into (made when missing)."""
    return params.setdefault(node, {}).setdefault(ROS_PARAMETERS, {})
