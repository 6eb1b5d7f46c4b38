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
The structure targets, measured on the source: module and function sizes, annotations.

No package module over 600 lines, ros/yaw_node.py at most 400, no function over 80 lines,
README.md at most 200 lines, module docstrings at most 12 lines each and 500 in all (the
reasoning lives in docs/). The share of annotated public functions is measured here too
(annotation_share): at least 90 % (mypy checks the bodies of the annotated ones,
test_types.py).
"""

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / 'fuzzy_yaw_ros'
# Being split by its owner as this lands; the test fails on any other.
KNOWN_LONG_MODULES: set[str] = set()
KNOWN_LONG_FUNCTIONS: set[str] = set()
ANNOTATED_AT_LEAST = 0.90
# A module docstring says what a reader needs to use or change the module: a summary line and
# a few more. The modules listed are being trimmed by their owners as this lands, and the
# ceiling on the total comes down with them to MODULE_DOCSTRINGS_TARGET.
MODULE_DOCSTRING_AT_MOST = 12
MODULE_DOCSTRINGS_TARGET = 500
MODULE_DOCSTRINGS_AT_MOST = 500
KNOWN_LONG_DOCSTRINGS: set[str] = set()


def _modules():
    return sorted(PACKAGE.rglob('*.py'))


def _name(path):
    return path.relative_to(PACKAGE).as_posix()


def function_lengths():
    """Return {'module function': lines} of every function and method (decorators included)."""
    out = {}
    for path in _modules():
        for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                start = min([node.lineno] + [d.lineno for d in node.decorator_list])
                key = f'{_name(path)} {node.name}'
                out[key] = max(out.get(key, 0), node.end_lineno - start + 1)
    return out


def module_docstring_lines(root=PACKAGE):
    """Return {module: source lines of its docstring} (0 for a module without one)."""
    out = {}
    for path in sorted(root.rglob('*.py')):
        body = ast.parse(path.read_text(encoding='utf-8')).body
        first = body[0] if body else None
        doc = isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) \
            and isinstance(first.value.value, str)
        out[path.relative_to(root).as_posix()] = first.end_lineno - first.lineno + 1 if doc else 0
    return out


def annotation_share(root=PACKAGE):
    """
    Return (annotated, public) over the public functions and public classes' methods.

    Annotated: a return annotation and one on every parameter but self/cls.
    """
    annotated = public = 0
    for path in sorted(root.rglob('*.py')):
        stack = [(ast.parse(path.read_text(encoding='utf-8')).body, False)]
        while stack:
            body, in_class = stack.pop()
            for node in body:
                if isinstance(node, ast.ClassDef) and not node.name.startswith('_'):
                    stack.append((node.body, True))
                elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) \
                        and not node.name.startswith('_'):
                    a = node.args
                    params = a.posonlyargs + a.args + a.kwonlyargs
                    static = any(getattr(d, 'id', '') == 'staticmethod'
                                 for d in node.decorator_list)
                    if in_class and params and not static and params[0].arg in ('self', 'cls'):
                        params = params[1:]
                    params += [p for p in (a.vararg, a.kwarg) if p]
                    public += 1
                    annotated += node.returns is not None and all(
                        p.annotation is not None for p in params)
    return annotated, public


def test_no_module_over_600_lines_and_yaw_node_at_most_400():
    lines = {_name(p): len(p.read_text(encoding='utf-8').splitlines()) for p in _modules()}
    assert {m for m, n in lines.items() if n > 600} <= KNOWN_LONG_MODULES
    assert lines['ros/yaw_node.py'] <= 400


def test_no_function_over_80_lines():
    long = {k for k, n in function_lengths().items() if n > 80}
    assert long <= KNOWN_LONG_FUNCTIONS, sorted(long - KNOWN_LONG_FUNCTIONS)


def test_the_readme_is_a_front_door():
    assert len((REPO / 'README.md').read_text(encoding='utf-8').splitlines()) <= 200


def test_the_annotated_share_does_not_fall(tmp_path):
    annotated, public = annotation_share()
    assert annotated / public >= ANNOTATED_AT_LEAST, f'{annotated} of {public}'
    (tmp_path / 'm.py').write_text('def f(x: int) -> int:\n    return x\n\n\n'
                                   'def g(x):\n    return x\n\n\n'
                                   'class C:\n    def h(self, y: str) -> None:\n        pass\n\n'
                                   '    def _private(self):\n        pass\n')
    assert annotation_share(tmp_path) == (2, 3)


def test_module_docstrings_are_short(tmp_path):
    lines = module_docstring_lines()
    long = {m for m, n in lines.items() if n > MODULE_DOCSTRING_AT_MOST}
    assert long <= KNOWN_LONG_DOCSTRINGS, sorted(long - KNOWN_LONG_DOCSTRINGS)
    total = sum(lines.values())
    assert total <= MODULE_DOCSTRINGS_AT_MOST, f'{total} lines of module docstrings'
    assert KNOWN_LONG_DOCSTRINGS or MODULE_DOCSTRINGS_AT_MOST <= MODULE_DOCSTRINGS_TARGET
    (tmp_path / 'long.py').write_text('"""\nSummary.\n\n' + 'More.\n' * 10 + '"""\n')
    (tmp_path / 'one.py').write_text('"""Summary."""\nimport os\n')
    (tmp_path / 'none.py').write_text('import os\n')
    assert module_docstring_lines(tmp_path) == {'long.py': 14, 'none.py': 0, 'one.py': 1}
