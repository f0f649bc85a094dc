"""Typed parameter specifications shared by the model, the nodes and ``config/neony.yaml``.

Each configurable value is declared once, as a dataclass field whose metadata says what it
means and which values are allowed. The nodes turn these specs into ROS parameter descriptors
(description and range), the YAML file mirrors the defaults (a test checks it), and every
bad value is refused with one sentence naming the parameter and the allowed values: a
:class:`UsageError`, the package's one error for "the user asked for something wrong".
"""

import argparse
from dataclasses import dataclass, field, fields, MISSING
import math
import re
from typing import Any, Callable, Optional, Sequence


class UsageError(ValueError):
    """The user asked for something not allowed: one sentence, what was wrong and what is allowed.

    Engines and nodes raise it; each executable turns it into its sentence on stderr and exit
    status 2 in one place (a node: :func:`neony_ros.ros.process.run_nodes`; a CLI: its
    ``main``).
    """


def plain_text(text: str) -> str:
    """Return docstring text as a terminal shows it: ``x`` and :func:`x` (reST markup) as x."""
    text = re.sub(r':[a-z]+:`~?([^`]+)`', r'\1', text)
    return re.sub(r'``(.+?)``', r'\1', text, flags=re.DOTALL)


class CommandLine(argparse.ArgumentParser):
    """The parser of every command: a usage error is one line, the help plain text.

    argparse prints its usage block before every error; here a bad command line is
    ``PROG: error: SENTENCE`` alone on stderr with exit status 2 (the usage is for ``-h``), and
    the help shows docstrings without their reStructuredText markup (:func:`plain_text`).
    Sub-commands (``add_subparsers``) get the same class.
    """

    def error(self, message: str):
        self.exit(2, f'{self.prog}: error: {message}\n')

    def format_help(self) -> str:
        return plain_text(super().format_help())

    def format_usage(self) -> str:
        return plain_text(super().format_usage())


@dataclass(frozen=True)
class Spec:
    """What a parameter means and which values it may take."""

    description: str
    low: Optional[float] = None
    high: Optional[float] = None
    choices: Optional[tuple] = None
    length: Optional[int] = None
    increasing: bool = False
    read_only: bool = False
    check: Optional[Callable[[Any], Optional[str]]] = None
    # A list parameter whose elements are strings (topic names, patterns) instead of numbers.
    strings: bool = False
    # What ``check`` allows, in words (a path, a pattern): ranges and choices cannot say it.
    words: Optional[str] = None

    def allowed(self) -> str:
        """Describe the allowed values in words, for error messages and descriptors."""
        parts = []
        if self.strings:
            parts.append('a list of strings')
        if self.words is not None:
            parts.append(self.words)
        if self.choices is not None:
            parts.append('one of ' + ', '.join(repr(c) for c in self.choices))
        if self.low is not None or self.high is not None:
            lo = '-inf' if self.low is None else _number(self.low)
            hi = 'inf' if self.high is None else _number(self.high)
            what = 'each element' if self.length is not None or self.increasing else 'a value'
            parts.append(f'{what} in [{lo}, {hi}]')
        if self.length is not None:
            parts.append(f'exactly {self.length} elements')
        if self.increasing:
            parts.append('strictly increasing')
        return ', '.join(parts) if parts else 'any value of the declared type'


def _number(value: float) -> str:
    return str(value) if isinstance(value, int) else f'{value:g}'


def param(default: Any, description: str, **kwargs) -> Any:
    """Declare a dataclass field that is also a ROS parameter."""
    spec = Spec(description=description, **kwargs)
    if isinstance(default, (list, tuple)):
        return field(default_factory=lambda: tuple(default), metadata={'spec': spec})
    return field(default=default, metadata={'spec': spec})


def specs(cls) -> dict:
    """Return ``{name: (default, Spec)}`` for every parameter field of a config dataclass."""
    out = {}
    for f in fields(cls):
        spec = f.metadata.get('spec')
        if spec is None:
            continue
        if f.default is not MISSING:
            default = f.default
        else:
            default = f.default_factory()
        out[f.name] = (default, spec)
    return out


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def coerce(value: Any, default: Any, spec: Spec) -> Any:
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


def check_value(name: str, value: Any, default: Any, spec: Spec) -> Optional[str]:
    """Return None when ``value`` is allowed for parameter ``name``, else one clear sentence."""
    def refuse(why: str) -> str:
        return f"parameter '{name}' {why}; allowed: {spec.allowed()}."

    if isinstance(default, bool):
        if not isinstance(value, bool):
            return refuse(f'must be a bool, got {value!r}')
    elif isinstance(default, int):
        if not isinstance(value, int) or isinstance(value, bool):
            return refuse(f'must be an integer, got {value!r}')
    elif isinstance(default, float):
        if not _is_number(value):
            return refuse(f'must be a number, got {value!r}')
    elif isinstance(default, str):
        if not isinstance(value, str):
            return refuse(f'must be a string, got {value!r}')
    elif isinstance(default, tuple) and spec.strings:
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
            return refuse(f'must be a list of strings, got {value!r}')
    elif isinstance(default, tuple):
        if not isinstance(value, (list, tuple)) or not all(_is_number(v) for v in value):
            return refuse(f'must be a list of numbers, got {value!r}')
    items: Sequence = value if isinstance(value, (list, tuple)) else [value]
    if spec.choices is not None and value not in spec.choices:
        return refuse(f'is {value!r}')
    for v in items:
        if _is_number(v) and not math.isfinite(v):
            return refuse(f'is not finite ({v!r})')
        if spec.low is not None and v < spec.low:
            return refuse(f'is {value!r}, below {_number(spec.low)}')
        if spec.high is not None and v > spec.high:
            return refuse(f'is {value!r}, above {_number(spec.high)}')
    if spec.length is not None and len(items) != spec.length:
        return refuse(f'has {len(items)} elements')
    if spec.increasing and any(b <= a for a, b in zip(items, items[1:])):
        return refuse(f'is {list(items)!r}, not strictly increasing')
    if spec.check is not None:
        why = spec.check(value)
        if why:
            return refuse(why)
    return None


def build(cls, values: dict):
    """Build config ``cls`` from ``values``, raising UsageError (a sentence) on a bad value.

    Unknown keys are refused as well: a misspelt parameter must not be silently ignored.
    """
    table = specs(cls)
    unknown = sorted(set(values) - set(table))
    if unknown:
        raise UsageError(
            f'unknown parameter(s) {", ".join(unknown)}; known: {", ".join(sorted(table))}.')
    kwargs = {}
    for name, value in values.items():
        default, spec = table[name]
        why = check_value(name, value, default, spec)
        if why:
            raise UsageError(why)
        if isinstance(default, tuple) and spec.strings:
            value = tuple(value)
        elif isinstance(default, tuple):
            value = tuple(float(v) for v in value)
        elif isinstance(default, float):
            value = float(value)
        kwargs[name] = value
    return cls(**kwargs)


def defaults(cls) -> dict:
    """Return the default value of every parameter of ``cls`` (tuples as lists, as YAML has)."""
    return {name: (list(d) if isinstance(d, tuple) else d) for name, (d, _) in specs(cls).items()}
