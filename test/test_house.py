"""The house rules of docs/architecture.md, read from the source: layers, names, sizes."""

import ast
from pathlib import Path
import re

import pytest

from neony_ros.config import registry

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / 'neony_ros'
MAX_FUNCTION_LINES = 100


def _layers() -> dict:
    """Return ``{folder or top-level module: layer}`` from the block in docs/architecture.md."""
    text = (ROOT / 'docs' / 'architecture.md').read_text()
    block = re.search(r'<!-- BEGIN layers[^>]*-->\s*```text\n(.*?)```', text, re.DOTALL)
    assert block, 'docs/architecture.md has no layers block'
    layers = {}
    for line in block.group(1).splitlines():
        number, rest = line.split(None, 1)
        places = rest.split('  ')[0].split()
        for place in places:
            layers[place.rstrip('/')] = int(number)
    return layers


LAYERS = _layers()


def _modules() -> dict:
    """Return ``{dotted module name: path}`` of every module of the package."""
    out = {}
    for path in PACKAGE.rglob('*.py'):
        rel = path.relative_to(ROOT).with_suffix('')
        parts = list(rel.parts)
        if parts[-1] == '__init__':
            parts = parts[:-1]
        out['.'.join(parts)] = path
    return out


MODULES = _modules()


def _place(module: str) -> str:
    """Return the folder (or top-level module file) of a module: ``launch``, ``names.py``."""
    parts = module.split('.')
    if len(parts) == 1:
        return '__init__.py'
    if (PACKAGE / parts[1]).is_dir():
        return parts[1]
    return parts[1] + '.py'


def _resolve(name: str) -> str:
    """Return the package module an imported dotted name is (its longest known prefix)."""
    parts = name.split('.')
    while parts and '.'.join(parts) not in MODULES:
        parts.pop()
    return '.'.join(parts)


def _imports(path: Path):
    """Yield ``(module imported, names taken, line)`` for every package import in a file."""
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith('neony_ros'):
                    yield _resolve(alias.name), [], node.lineno
        elif isinstance(node, ast.ImportFrom) and node.module and \
                node.module.startswith('neony_ros') and node.level == 0:
            for alias in node.names:
                sub = f'{node.module}.{alias.name}'
                if sub in MODULES:
                    yield sub, [], node.lineno
                else:
                    yield _resolve(node.module), [alias.name], node.lineno


def test_the_layers_block_names_every_folder_and_top_level_module():
    places = {p.name for p in PACKAGE.iterdir()
              if p.is_dir() and (p / '__init__.py').exists()}
    places |= {p.name for p in PACKAGE.glob('*.py')} - {'__init__.py'}
    assert set(LAYERS) == places


def test_the_top_level_holds_at_most_four_modules():
    assert len([p for p in PACKAGE.glob('*.py') if p.name != '__init__.py']) <= 4


def test_imports_go_down_the_layers_or_stay_in_their_folder():
    wrong = []
    for module, path in MODULES.items():
        here = _place(module)
        for target, _, line in _imports(path):
            there = _place(target)
            if there == here or there == '__init__.py':
                continue
            if LAYERS[there] > LAYERS[here]:
                wrong.append(f'{path.relative_to(ROOT)}:{line} imports {target} '
                             f'(layer {LAYERS[there]} from layer {LAYERS[here]})')
    assert not wrong, '\n'.join(wrong)


def test_no_two_modules_import_each_other():
    graph = {m: {t for t, _, _ in _imports(p) if t != m} for m, p in MODULES.items()}
    cycles = []

    def visit(node, stack, on_stack, done):
        on_stack.add(node)
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if nxt in on_stack:
                cycles.append(stack[stack.index(nxt):] + [nxt])
            elif nxt not in done:
                visit(nxt, stack, on_stack, done)
        stack.pop()
        on_stack.discard(node)
        done.add(node)

    done = set()
    for module in sorted(graph):
        if module not in done:
            visit(module, [], set(), done)
    # A package's __init__ re-exporting its own modules is not a cycle of two modules.
    real = [c for c in cycles if not all(m.startswith(c[0].rsplit('.', 1)[0]) for m in c)
            or len(set(c)) > 1 and not any(MODULES[m].name == '__init__.py' for m in c)]
    assert not real, '\n'.join(' -> '.join(c) for c in real)


def test_no_module_imports_a_private_name_of_another():
    wrong = []
    for module, path in MODULES.items():
        for target, names, line in _imports(path):
            wrong += [f'{path.relative_to(ROOT)}:{line} takes {target}.{n}'
                      for n in names if n.startswith('_') and target != module]
    assert not wrong, '\n'.join(wrong)


def test_only_a_package_init_re_exports_names():
    wrong = [f'{path.relative_to(ROOT)}:{i}'
             for path in MODULES.values() if path.name != '__init__.py'
             for i, line in enumerate(path.read_text().splitlines(), 1)
             if line.startswith('from neony_ros') and 'noqa: F401' in line]
    assert not wrong, 'a re-export outside a package __init__.py: ' + ', '.join(wrong)


def test_an_init_that_re_exports_declares_its_surface():
    for module, path in MODULES.items():
        if path.name != '__init__.py':
            continue
        tree = ast.parse(path.read_text())
        imports = [n for n in tree.body if isinstance(n, ast.ImportFrom)]
        declared = any(isinstance(n, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == '__all__' for t in n.targets) for n in tree.body)
        assert not imports or declared, f'{module} re-exports names without __all__'


def test_no_function_is_longer_than_100_lines():
    long = []
    for path in MODULES.values():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    long.append(f'{path.relative_to(ROOT)}:{node.lineno} {node.name} '
                                f'({lines} lines)')
    assert not long, '\n'.join(long)


def test_nodes_holds_only_the_registry_nodes():
    names = {n.name for n in registry.NODES}
    modules = {p.stem for p in (PACKAGE / 'nodes').glob('*.py')} - {'__init__'}
    assert modules == names


@pytest.mark.parametrize('entry', registry.NODES, ids=lambda e: e.name)
def test_every_registry_node_has_its_module_main_and_config(entry):
    import importlib
    module = importlib.import_module(entry.module)
    assert callable(module.main)
    assert registry.config_class(entry.name).__name__ == entry.config.split(':')[1]


def test_no_module_but_the_registry_lists_node_executables():
    executables = {n.executable for n in registry.NODES}
    wrong = []
    for path in MODULES.values():
        if path == PACKAGE / 'config' / 'registry.py':
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
                found = [e.value for e in node.elts if isinstance(e, ast.Constant)
                         and e.value in executables]
                if len(found) > 1:
                    wrong.append(f'{path.relative_to(ROOT)}:{node.lineno} {found}')
    assert not wrong, '\n'.join(wrong)


def test_setup_installs_a_console_script_per_registry_node():
    text = (ROOT / 'setup.py').read_text()
    assert "runpy.run_path(str(HERE / PACKAGE / 'config' / 'registry.py'))['NODES']" in text
    from importlib import metadata
    scripts = {ep.name: ep.value for ep in metadata.entry_points(group='console_scripts')
               if ep.value.startswith('neony_ros.')}
    for entry in registry.NODES:
        assert scripts.get(entry.executable) == f'{entry.module}:main'
