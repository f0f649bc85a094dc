"""docs/nodes.md's parameter tables are the typed specs, regenerated: they cannot drift."""

import glob
import os
import re

import pytest

from harness import REPO
from neony_ros import params
from neony_ros.config import docs as docs_params

PAGE = os.path.join(REPO, 'docs', 'nodes.md')


def test_the_parameter_tables_of_docs_nodes_md_are_the_specs_regenerated():
    with open(PAGE) as f:
        text = f.read()
    assert docs_params.render(text) == text, (
        'docs/nodes.md differs from the parameter specs: run python -m neony_ros.config.docs')


def test_every_node_has_one_table_and_every_parameter_one_row():
    with open(PAGE) as f:
        text = f.read()
    for node, specs in docs_params.node_specs().items():
        table = docs_params.table(node, specs)
        assert docs_params.block(node, specs) in text, node
        assert table.count('\n') == len(specs) + 2, node
        for name, (default, spec) in specs.items():
            cell = docs_params._cell
            row = (f'| `{name}` | {cell(docs_params.default_text(default))} | '
                   f'{cell(docs_params.allowed_text(default, spec))} | '
                   f'{cell(spec.description)} |')
            assert row in table.splitlines(), (node, name)


def test_the_table_shows_defaults_choices_ranges_and_read_only():
    spec = params.Spec('How much. | A pipe, a <tag> and a*b.', low=0, high=1, read_only=True)
    table = docs_params.table('x', {'a': (0.5, spec), 'b': (True, params.Spec('A flag.')),
                                    'c': ('off', params.Spec('Mode.', choices=('off', 'on'))),
                                    'd': ((1.0, 2.0), params.Spec('Edges.', length=2)),
                                    'e': ((), params.Spec('Topics.', strings=True)),
                                    'f': ('', params.Spec('Path.', words='a path'))})
    rows = table.splitlines()
    assert rows[2] == ('| `a` | 0.5 | a value in [0, 1], read-only | '
                       'How much. \\| A pipe, a &lt;tag> and a\\*b. |')
    assert rows[3] == '| `b` | true | bool | A flag. |'
    assert rows[4] == "| `c` | `off` | one of 'off', 'on' | Mode. |"
    assert rows[5] == '| `d` | [1.0, 2.0] | exactly 2 elements | Edges. |'
    assert rows[6] == '| `e` | [] | a list of strings | Topics. |'
    assert rows[7] == "| `f` | '' | a path | Path. |"


def test_a_page_without_a_node_s_markers_is_refused_and_check_mode_reports_drift(tmp_path):
    with open(PAGE) as f:
        text = f.read()
    with pytest.raises(ValueError, match='missing'):
        docs_params.render(text.replace('<!-- END params player -->', ''))
    stale = tmp_path / 'nodes.md'
    stale.write_text(text.replace('| `tau_min` | ', '| `tau_min` | 99 | x | y |\n| `old` | ', 1))
    assert docs_params.main(['--page', str(stale), '--check']) == 1
    assert docs_params.main(['--page', str(stale)]) == 0
    assert stale.read_text() == text
    assert docs_params.main(['--page', str(stale), '--check']) == 0


def _anchor(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r'[^\w\- ]', '', heading.strip().lower()).replace(' ', '-')


def _headings(path: str) -> set:
    with open(path) as f:
        text = re.sub(r'```.*?```', '', f.read(), flags=re.DOTALL)
    return {_anchor(m) for m in re.findall(r'^#+ (.+)$', text, flags=re.MULTILINE)}


def test_every_relative_link_of_the_readme_and_the_docs_resolves():
    pages = [os.path.join(REPO, 'README.md')] + sorted(glob.glob(os.path.join(REPO, 'docs',
                                                                             '*.md')))
    broken = []
    for page in pages:
        with open(page) as f:
            text = re.sub(r'```.*?```', '', f.read(), flags=re.DOTALL)
        for target in re.findall(r'\]\(([^)\s]+)\)', text):
            if re.match(r'[a-z]+:', target):
                continue
            path, _, anchor = target.partition('#')
            full = os.path.normpath(os.path.join(os.path.dirname(page), path)) if path else page
            if not full.startswith(REPO + os.sep) or not os.path.exists(full):
                broken.append(f'{os.path.relpath(page, REPO)}: {target}')
            elif anchor and full.endswith('.md') and anchor not in _headings(full):
                broken.append(f'{os.path.relpath(page, REPO)}: {target} (no such heading)')
    assert not broken, broken
