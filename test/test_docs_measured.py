"""Every measured figure of the README and docs/ says when it was measured and what prints it.

The convention (docs/testing.md): a paragraph, list, table or list item of README.md or
docs/*.md that says *measured* carries the date it was measured (YYYY-MM-DD) and the command
that prints it (in backticks: ``make ...``, ``neony_...``, ``python -m ...``, ``.venv/bin/...``,
``ros2 ...``), or says that no command prints it today. A date or command given earlier in
the same section (up to the next heading), or a code block there with the command, covers
what follows it. Headings and "not measured" state no figure.
"""

import glob
import os
import re
from typing import Iterator, List, Tuple

from harness import REPO

DATE = re.compile(r'\b20\d\d-\d\d-\d\d\b')
COMMAND = re.compile(r'`(make [a-z-]+|neony_[a-z]+(?![\w/.])|python3? -m [\w.]+|\.venv/bin/\w+|'
                     r'ros2 \w+)[^`]*`|no command prints it')
CODE_COMMAND = re.compile(r'(^|\s|\$ )(make |neony_[a-z]+ |python3? -m |\.venv/bin/)', re.M)
MEASURED = re.compile(r'(?<!not )\bmeasured\b', re.IGNORECASE)


def blocks(text: str) -> Iterator[Tuple[str, str]]:
    """Yield ``(kind, text)`` of a Markdown page: ``heading``, ``code`` or ``block``."""
    for part in re.split(r'(```.*?```)', text, flags=re.DOTALL):
        if part.startswith('```'):
            yield 'code', part
            continue
        for para in re.split(r'\n\s*\n', part):
            lines: List[str] = []
            for line in para.strip('\n').split('\n'):
                if re.match(r'#+ ', line):
                    if lines:
                        yield 'block', '\n'.join(lines)
                        lines = []
                    yield 'heading', line
                else:
                    lines.append(line)
            if lines:
                yield 'block', '\n'.join(lines)


def unmarked(text: str) -> List[str]:
    """Return the blocks of a page that say *measured* without a date or a command."""
    found, dated, commanded = [], False, False
    for kind, block in blocks(text):
        if kind == 'heading':
            dated, commanded = bool(DATE.search(block)), False
            continue
        if kind == 'code':
            commanded = commanded or bool(CODE_COMMAND.search(block))
            continue
        dated = dated or bool(DATE.search(block))
        commanded = commanded or bool(COMMAND.search(block))
        if MEASURED.search(block) and not (dated and commanded):
            found.append(block)
    return found


def test_a_measured_figure_without_its_date_or_command_is_found():
    assert unmarked('The run took 293 s (measured).') == ['The run took 293 s (measured).']
    assert unmarked('Measured 2026-12-25 on two cores: 293 s.')  # no command
    assert unmarked('Measured with `make run`: 293 s.')  # no date
    assert not unmarked('Measured 2026-12-25, `make run`: 293 s.')
    assert not unmarked('Measured 2026-12-13 by hand; no command prints it today: 0.5 s.')
    assert not unmarked('## Speed (measured)\n\nNothing here is not measured.')
    # The section's command and date cover what follows, until the next heading.
    section = '## Run (2026-12-25)\n\n```\nmake run\n```\n\nMeasured: 293 s.'
    assert not unmarked(section)
    assert unmarked(section.replace('\n\nMeasured', '\n\n## Other\n\nMeasured'))


def test_every_measured_figure_of_the_readme_and_docs_has_its_date_and_command():
    pages = [os.path.join(REPO, 'README.md'), *sorted(glob.glob(os.path.join(REPO, 'docs',
                                                                              '*.md')))]
    missing = {os.path.relpath(page, REPO): unmarked(open(page, encoding='utf-8').read())
               for page in pages}
    missing = {page: blocks for page, blocks in missing.items() if blocks}
    assert not missing, ('measured without the date (YYYY-MM-DD) or the command that prints '
                         f'it: {missing}')
