"""The bridge between typed config dataclasses and ROS parameters (descriptors, checks)."""

from typing import Callable, Optional, Sequence

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

from neony_ros import params


class ConfigError(ValueError):
    """A parameter value that is not allowed; the message is one sentence for the user."""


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


def _coerce(value, default, spec: params.Spec):
    """Read a value the way the user meant it.

    An integer written for a floating-point parameter (``1`` for ``1.0``) is that number, and
    for a choice among ``'on'``/``'off'`` YAML's bools (``-p elation_mode:=off`` parses as
    false) are those words.
    """
    if spec.strings:
        if value is None:  # YAML's empty list `[]` reaches rclpy as a parameter not set
            return ()
        if isinstance(value, str):  # `-p topics:=/a`: a list of one
            return (value,)
    if isinstance(value, bool) and spec.choices and {'on', 'off'} <= set(spec.choices):
        return 'on' if value else 'off'
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(default, tuple) and isinstance(value, (list, tuple)):
        return [float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in value]
    return value


def declare_config(node: Node, cls, on_change: Optional[Callable] = None,
                   extra: Sequence[str] = ()):
    """Declare every parameter of config dataclass ``cls`` on ``node``; return the config.

    Values from ``--params-file``/``-p`` are checked here with the project's own sentences
    (raising :class:`ConfigError`), an override naming no declared parameter is refused rather
    than ignored, and later ``set_parameters`` calls are validated before they apply; after a
    successful change ``on_change(new_config)`` runs. ``extra`` names parameters the node
    declares itself.
    """
    table = params.specs(cls)
    overrides = dict(getattr(node, '_parameter_overrides', {}))
    known = set(table) | set(extra) | {'use_sim_time'}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ConfigError(
            f"node '{node.get_name()}' has no parameter(s) {', '.join(unknown)}; "
            f"its parameters are {', '.join(sorted(known))}.")
    values = {}
    for name, (default, spec) in table.items():
        value = default
        if name in overrides:
            value = _coerce(overrides[name].value, default, spec)
            why = params.check_value(name, value, default, spec)
            if why:
                raise ConfigError(why)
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


def set_parameter(node: Node, name: str, value) -> SetParametersResult:
    """Set one parameter on ``node`` (a convenience for launchers and tests)."""
    return node.set_parameters([Parameter(name, value=value)])[0]

