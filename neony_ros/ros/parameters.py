"""The bridge between typed config dataclasses and ROS parameters (descriptors, checks).

Where a value comes from: rcl merges ``--params-file`` files and ``-p`` arguments (and a
node's ``parameter_overrides``) into the overrides a node sees; the bridge reads each of its
parameters' merged value through rclpy's public ``declare_parameter``. Which names the user
*meant for this node* it reads from the command line itself (PyYAML on the params files), so a
key under a wildcard section such as ``/**`` that the node does not have is ignored (a shared
params file carries ``use_sim_time`` or a common ``seed`` for every node), while an unknown
key in the node's own section or a ``-p`` is refused with one sentence.
"""

import re
import sys
from typing import Callable, Iterable, Optional, Sequence
import weakref

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.context import Context
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.utilities import get_default_context

from neony_ros import params
from neony_ros.config.files import read_params_file, ROS_PARAMETERS
from neony_ros.params import UsageError

# The ROS arguments each context was initialised with (rclpy keeps them private): recorded by
# run_node and InProcessGraph; a context nobody recorded is taken to use sys.argv, as
# rclpy.init() does without args.
_CONTEXT_ARGS = weakref.WeakKeyDictionary()
# Declared by rclpy itself on every node.
_ROS_OWN = {'use_sim_time'}


def _descriptor(name: str, default, spec: params.Spec) -> ParameterDescriptor:
    d = ParameterDescriptor(name=name, description=spec.description,
                            additional_constraints=f'Allowed: {spec.allowed()}.',
                            read_only=spec.read_only)
    scalar = not isinstance(default, (tuple, list, str, bool))
    if scalar and spec.low is not None and spec.high is not None:
        if isinstance(default, int):
            d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                            step=1)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                         to_value=float(spec.high), step=0.0)]
    return d


# The reading of a value the user wrote lives with the specs (the launcher checks --set and
# --sweep values the same way before any node starts).
_coerce = params.coerce


def remember_args(context: Context, args: Optional[Sequence[str]]) -> None:
    """Record the arguments ``context`` was initialised with (None: ``sys.argv``)."""
    _CONTEXT_ARGS[context] = list(sys.argv if args is None else args)


def _ros_args(args: Sequence[str]) -> list:
    """Return the arguments inside ``--ros-args ... [--]`` blocks."""
    out, inside = [], False
    for arg in args:
        if arg == '--ros-args':
            inside = True
        elif arg == '--':
            inside = False
        elif inside:
            out.append(arg)
    return out


def _node_pattern(key: str):
    """Compile a params-file node key (``decision``, ``/ns/decision``, ``/**``) to a regex."""
    parts = []
    for segment in key.strip('/').split('/'):
        if segment == '**':
            parts.append('(/[^/]+)*')
        else:
            parts.append('/' + '[^/]*'.join(re.escape(p) for p in segment.split('*')))
    return re.compile('^' + ''.join(parts) + '$')


def _flatten(values: dict, prefix: str = '') -> Iterable[str]:
    for name, value in values.items():
        if isinstance(value, dict):
            yield from _flatten(value, f'{prefix}{name}.')
        else:
            yield f'{prefix}{name}'


def check_params_files(args: Sequence[str]) -> None:
    """Refuse (UsageError, one sentence) a ``--params-file`` that is missing or not one.

    Checked before ``rclpy.init``, whose refusal of such a file is rcl's own two lines.
    """
    ros = _ros_args(args)
    for flag, value in zip(ros, ros[1:]):
        if flag == '--params-file':
            read_params_file(value)


def addressed_names(node_fqn: str, args: Sequence[str]) -> tuple:
    """Return (own, shared): the parameter names the command line gives node ``node_fqn``.

    ``own`` are the names in a params-file section naming this node exactly and in ``-p``
    arguments (``-p name:=v`` or ``-p node:name:=v``); ``shared`` are those only in wildcard
    sections (``/**``, ``/*/decision``) that match the node.
    """
    own, shared = set(), set()
    ros = _ros_args(args)
    for flag, value in zip(ros, ros[1:]):
        if flag == '--params-file':
            for key, section in read_params_file(value).items():
                if not _node_pattern(str(key)).match(node_fqn):
                    continue
                names = set(_flatten(section.get(ROS_PARAMETERS) or {}))
                (shared if '*' in str(key) else own).update(names)
        elif flag in ('-p', '--param') and ':=' in value:
            target = value.split(':=', 1)[0]
            node, _, name = target.rpartition(':')
            if not node or _node_pattern(node).match(node_fqn):
                own.add(name)
    return own, shared - own


def _command_line(node: Node) -> list:
    context = node.context
    if context in _CONTEXT_ARGS:
        return _CONTEXT_ARGS[context]
    return list(sys.argv) if context is get_default_context() else []


def _override(node: Node, name: str):
    """Return the value rcl's merged overrides give ``name`` for ``node``, or None.

    Declaring with dynamic typing and no default yields the override (or NOT_SET); the probe is
    undeclared at once so that the real declaration carries the typed descriptor.
    """
    probe = node.declare_parameter(name, None, ParameterDescriptor(dynamic_typing=True))
    node.undeclare_parameter(name)
    return None if probe.type_ == Parameter.Type.NOT_SET else probe.value


def declare_config(node: Node, cls, on_change: Optional[Callable] = None,
                   extra: Sequence[str] = ()):
    """Declare every parameter of config dataclass ``cls`` on ``node``; return the config.

    Values from ``--params-file``/``-p`` are checked here with the project's own sentences
    (raising :class:`UsageError`); a name in the node's own params-file section or in a
    ``-p`` that the node does not have is refused rather than ignored, a wildcard-section name
    it does not have is ignored; later ``set_parameters`` calls are validated before they
    apply; after a successful change ``on_change(new_config)`` runs. ``extra`` names
    parameters the node declares itself.
    """
    table = params.specs(cls)
    own, _ = addressed_names(node.get_fully_qualified_name(), _command_line(node))
    known = set(table) | set(extra) | _ROS_OWN
    unknown = sorted(own - known)
    if unknown:
        raise UsageError(_no_such_parameters(node.get_name(), unknown, known))
    values = {}
    for name, (default, spec) in table.items():
        value = _override(node, name)
        if value is None:
            value = default
        else:
            value = _coerce(value, default, spec)
            why = params.check_value(name, value, default, spec)
            if why:
                raise UsageError(why)
        values[name] = value
        if spec.strings and not value:
            # rclpy infers an empty list's type as a byte array: declare a string array, left
            # unset (read back as the empty list).
            value = Parameter.Type.STRING_ARRAY
        node.declare_parameter(name, list(value) if isinstance(value, tuple) else value,
                               _descriptor(name, default, spec), ignore_override=True)

    def validate(changed):
        for p in changed:
            if p.name in table:
                default, spec = table[p.name]
                why = params.check_value(p.name, _coerce(p.value, default, spec), default, spec)
                if why:
                    return SetParametersResult(successful=False, reason=why)
        return SetParametersResult(successful=True)

    def applied(changed):
        if on_change is not None and any(p.name in table for p in changed):
            on_change(current_config(node, cls))

    node.add_on_set_parameters_callback(validate)
    node.add_post_set_parameters_callback(applied)
    return params.build(cls, values)


def _no_such_parameters(node_name: str, unknown, known) -> str:
    return (f"node '{node_name}' has no parameter(s) {', '.join(unknown)}; "
            f"its parameters are {', '.join(sorted(known))}.")


def current_config(node: Node, cls):
    """Build config ``cls`` from the node's current parameter values."""
    table = params.specs(cls)
    return params.build(cls, {name: _coerce(_value(node, name), default, spec)
                              for name, (default, spec) in table.items()})


def _value(node: Node, name: str):
    """Return a parameter's value; None for a string list declared empty (left unset)."""
    try:
        return node.get_parameter(name).value
    except ParameterUninitializedException:
        return None


def declare_own(node: Node, name: str) -> dict:
    """Declare the parameters registry node ``name`` declares beside its config; return them.

    They are read-only (files read at start-up): ``{param: value}``, pass the names as
    ``declare_config``'s ``extra``.
    """
    from neony_ros.config.registry import own_specs

    values = {}
    for param, (default, spec) in own_specs(name).items():
        node.declare_parameter(param, default, _descriptor(param, default, spec))
        values[param] = node.get_parameter(param).value
    return values


def set_parameter(node: Node, name: str, value) -> SetParametersResult:
    """Set one parameter on ``node`` (a convenience for launchers and tests)."""
    return node.set_parameters([Parameter(name, value=value)])[0]

