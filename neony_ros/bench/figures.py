"""The targets of ``make bench`` in one table: each benchmark records its figures here.

A benchmark calls :func:`record` with a figure, its value and its target; when the environment
names a file (:data:`FIGURES_ENV`, set by ``make bench``) the row is appended to it as a JSON
line, otherwise nothing happens. ``python -m neony_ros.bench.figures FILE`` prints the rows as
one table (figure, value, target, met or not), in the order they were measured.
"""

import argparse
import json
import os
from pathlib import Path
import sys

FIGURES_ENV = 'NEONY_BENCH_FIGURES'


def record(figure: str, value: float, target: str, met: bool, unit: str = '') -> None:
    """Append one measured figure to the file named by :data:`FIGURES_ENV` (if set)."""
    path = os.environ.get(FIGURES_ENV)
    if not path:
        return
    row = {'figure': figure, 'value': float(value), 'unit': unit, 'target': target,
           'met': bool(met)}
    with open(path, 'a') as f:
        f.write(json.dumps(row) + '\n')


def table(rows) -> str:
    """Return the rows as a Markdown table."""
    lines = ['| figure | now | target | met |', '|---|---|---|---|']
    for r in rows:
        value = f'{r["value"]:.3g}' + (f' {r["unit"]}' if r['unit'] else '')
        lines.append(f'| {r["figure"]} | {value} | {r["target"]} | '
                     f'{"yes" if r["met"] else "no"} |')
    return '\n'.join(lines)


def main(argv=None) -> int:
    """Print the table of a figures file; exit 2 when it is missing or empty."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('file', help='the JSON-lines file the benchmarks wrote')
    a = p.parse_args(argv)
    path = Path(a.file)
    try:
        rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    except (OSError, ValueError) as exc:
        print(f'error: cannot read the figures in {path}: {exc}', file=sys.stderr)
        return 2
    if not rows:
        print(f'error: {path} holds no figures (did the benchmarks run with '
              f'{FIGURES_ENV} set?).', file=sys.stderr)
        return 2
    print(f'\nmake bench: the targets ({sum(r["met"] for r in rows)} of {len(rows)} met)')
    print(table(rows))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
