# Copyright 2026 fuzzy_yaw_ros maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The package's import graph: no cycle, and eval/ and ros/ never import each other both ways.

The graph is read from the source (every import statement, inside functions too), so
it is the real dependency graph, not only what runs at import time.
"""

import ast
from pathlib import Path
import subprocess
import sys

PACKAGE = Path(__file__).resolve().parents[1] / 'fuzzy_yaw_ros'


def _module_name(root, path):
    parts = list(path.relative_to(root.parent).with_suffix('').parts)
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def import_graph(root):
    """Return {module: {modules it imports}} of the package at `root` (dotted names)."""
    modules = {_module_name(root, p): p for p in root.rglob('*.py')}
    graph = {m: set() for m in modules}
    for mod, path in modules.items():
        package = mod if path.name == '__init__.py' else mod.rpartition('.')[0]
        for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ''
                if node.level:
                    up = package.split('.')[:len(package.split('.')) - node.level + 1]
                    base = '.'.join(up + ([node.module] if node.module else []))
                targets = [f'{base}.{a.name}' if f'{base}.{a.name}' in modules else base
                           for a in node.names]
            else:
                continue
            for target in targets:
                while target and target not in modules:  # a name inside a module
                    target = target.rpartition('.')[0]
                if target and target != mod:
                    graph[mod].add(target)
    return graph


def cycles(graph):
    """Return the import cycles: each strongly connected set of modules, as a sorted tuple."""
    order, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        order[v] = low[v] = len(order)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in order:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], order[w])
        if low[v] == order[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(tuple(sorted(component)))

    for v in sorted(graph):
        if v not in order:
            visit(v)
    return found


def _layer(module):
    return module.split('.')[1] if module.count('.') else ''


def test_the_package_has_no_import_cycle():
    assert cycles(import_graph(PACKAGE)) == []


def test_eval_and_ros_do_not_import_each_other_both_ways():
    graph = import_graph(PACKAGE)
    ways = {(_layer(a), _layer(b)) for a in graph for b in graph[a]}
    assert not {('eval', 'ros'), ('ros', 'eval')} <= ways


def test_core_imports_nothing_above_it():
    graph = import_graph(PACKAGE)
    above = {f'{a} -> {b}' for a in graph if _layer(a) == 'core' for b in graph[a]
             if _layer(b) not in ('core', 'errors', 'atomic', '') and b != 'fuzzy_yaw_ros'}
    assert above == set()


def test_the_check_finds_a_cycle(tmp_path):
    pkg = tmp_path / 'pkg'
    (pkg / 'sub').mkdir(parents=True)
    (pkg / '__init__.py').write_text('')
    (pkg / 'sub' / '__init__.py').write_text('from .b import B\n')
    (pkg / 'a.py').write_text('def f():\n    from .sub.b import B\n    return B\n')
    (pkg / 'sub' / 'b.py').write_text('from .. import a\nB = 1\n')
    (pkg / 'c.py').write_text('from . import a\n')
    graph = import_graph(pkg)
    assert graph['pkg.c'] == {'pkg.a'} and graph['pkg.a'] == {'pkg.sub.b'}
    assert cycles(graph) == [('pkg.a', 'pkg.sub.b')]


def argparse_users(root):
    """Return the modules of the package at `root` that import argparse (anywhere in them)."""
    users = set()
    for path in root.rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ''] if isinstance(node, ast.ImportFrom) else [])
            if any(n.split('.')[0] == 'argparse' for n in names):
                users.add(_module_name(root, path))
    return users


def test_only_the_cli_parses_arguments_and_no_library_imports_the_cli():
    outside = {m for m in argparse_users(PACKAGE) if _layer(m) != 'cli'}
    assert outside == set()
    graph = import_graph(PACKAGE)
    upward = {f'{a} -> {b}' for a in graph if _layer(a) not in ('cli', 'entry', '__main__')
              for b in graph[a] if _layer(b) == 'cli'}
    assert upward == set()


def test_the_check_finds_argparse(tmp_path):
    pkg = tmp_path / 'pkg'
    (pkg / 'cli').mkdir(parents=True)
    (pkg / '__init__.py').write_text('')
    (pkg / 'cli' / '__init__.py').write_text('import argparse\n')
    (pkg / 'lib.py').write_text('def f():\n    from argparse import Namespace\n')
    assert argparse_users(pkg) == {'pkg.cli', 'pkg.lib'}


# What `fuzzy-yaw --help` must not load: ROS, the optional libraries, the bag reader's.
HEAVY = ('rclpy', 'sensor_msgs', 'vision_msgs', 'geometry_msgs', 'diagnostic_msgs', 'std_msgs',
         'ament_index_python', 'sklearn', 'matplotlib', 'cv2', 'scipy', 'threadpoolctl',
         'rosbags', 'mcap', 'yaml', 'tqdm')


def heavy_modules_after(statement):
    """Return the HEAVY modules a fresh interpreter has loaded after `statement`."""
    code = (f'import sys\n{statement}\n'
            'print(sorted({m.split(".")[0] for m in sys.modules} & set(sys.argv[1:])))')
    out = subprocess.run([sys.executable, '-c', code, *HEAVY], capture_output=True, text=True,
                         check=True, cwd=PACKAGE.parent, timeout=120)
    return out.stdout.strip()


def test_the_command_line_loads_no_ros_no_optional_library_and_no_bag_reader():
    """The parser of every subcommand is built from light modules (their work imports the rest)."""
    assert heavy_modules_after('import fuzzy_yaw_ros.cli as c; c.build_parser()') == '[]'


def test_the_heavy_module_check_sees_one():
    assert heavy_modules_after('import fuzzy_yaw_ros.data.bag') == "['rosbags', 'yaml']"
