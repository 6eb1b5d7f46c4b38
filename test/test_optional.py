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
Optional test libraries: a plain ROS workspace skips those tests, scripts/test.sh and CI never.

The workspace is imitated by hiding the libraries: a directory first on PYTHONPATH holds a
package of each name whose import fails, as a missing one does.
"""

import ast
import os
from pathlib import Path
import re
import subprocess
import sys

from optional import ALL_TESTS, LIBRARIES, need
import pytest

TEST = Path(__file__).resolve().parent
REPO = TEST.parent


def test_a_missing_library_skips_with_how_to_get_it(monkeypatch):
    monkeypatch.delenv(ALL_TESTS, raising=False)
    monkeypatch.setitem(sys.modules, 'sklearn', None)   # import sklearn now fails
    with pytest.raises(pytest.skip.Exception) as skip:
        need('sklearn')
    assert str(skip.value) == ("sklearn is not installed (needed by the benchmark's regression "
                               "baselines): pip install -c constraints.txt '.[eval]', or bash "
                               'scripts/setup.sh')


def test_a_missing_library_fails_when_every_test_must_run(monkeypatch):
    monkeypatch.setenv(ALL_TESTS, '1')
    monkeypatch.setitem(sys.modules, 'hypothesis', None)
    with pytest.raises(ImportError, match=r'hypothesis is missing but FUZZY_YAW_ALL_TESTS=1 '
                       r'\(scripts/test.sh, CI\) runs every test: pip install -r '
                       r'requirements/test.txt'):
        need('hypothesis')


def test_an_installed_library_is_returned_in_both_modes(monkeypatch):
    monkeypatch.setitem(LIBRARIES, 'json', ('a test', 'it is in the standard library'))
    for value in ('1', ''):
        monkeypatch.setenv(ALL_TESTS, value)
        assert need('json') is sys.modules['json']


def test_scripts_test_sh_runs_every_test():
    """The README's test command (and so .ci/run, which calls it) turns skips into failures."""
    lines = (REPO / 'scripts/test.sh').read_text().splitlines()
    export = lines.index(f'export {ALL_TESTS}=1')
    run = next(i for i, line in enumerate(lines) if '-m pytest' in line)
    assert export < run
    assert 'scripts/test.sh' in (REPO / '.ci/run').read_text().splitlines()[-1]


def _module_level_imports(tree):
    """Yield the top-level module names a file imports outside any function."""
    def walk(node, in_function):
        for child in ast.iter_child_nodes(node):
            inside = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
            if not inside and isinstance(child, ast.Import):
                yield from (a.name.split('.')[0] for a in child.names)
            elif not inside and isinstance(child, ast.ImportFrom) and child.module:
                yield child.module.split('.')[0]
            yield from walk(child, inside)
    yield from walk(tree, False)


def test_no_test_file_imports_an_optional_library_but_through_need():
    """A module-level import would fail the collection of a plain workspace instead of skipping."""
    bad = []
    for path in sorted(TEST.rglob('*.py')):
        names = set(_module_level_imports(ast.parse(path.read_text())))
        bad += [f'{path.name}: {n}' for n in sorted(names & set(LIBRARIES))]
    assert bad == []


def _hide(libraries, where):
    """Make a directory whose packages stand in for `libraries`, each failing to import."""
    for name in libraries:
        (where / name).mkdir(parents=True)
        (where / name / '__init__.py').write_text(
            f'raise ModuleNotFoundError("{name} is hidden by test_optional", name={name!r})\n')
    return where


def _pytest_without(libraries, tmp_path, *args):
    env = {k: v for k, v in os.environ.items() if k != ALL_TESTS}
    hidden = _hide(libraries, tmp_path / 'hidden')
    env['PYTHONPATH'] = os.pathsep.join([str(hidden)] + [p for p in env.get('PYTHONPATH', '')
                                                         .split(os.pathsep) if p])
    # -p no:hypothesispytest: hypothesis's own pytest plugin, absent without hypothesis.
    return subprocess.run([sys.executable, '-m', 'pytest', '-p', 'no:hypothesispytest',
                           '-p', 'no:cacheprovider', '-rs', '-q', *args], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=300)


def test_a_workspace_without_them_collects_every_module_and_skips_what_needs_them(tmp_path):
    proc = _pytest_without(LIBRARIES, tmp_path, 'test/core/test_core_properties.py',
                           'test/robustness/test_fuzz_features.py', 'test/core/test_peers.py',
                           'test/test_types.py', 'test/eval/test_benchmark.py')
    out = proc.stdout
    assert proc.returncode == 0, out[-3000:]
    summary = out.strip().splitlines()[-1]
    skipped = re.search(r'(\d+) skipped', summary)
    assert ' passed' in summary and 'failed' not in summary and 'error' not in summary, summary
    # Module skips (hypothesis, 2 files), test skips: 3 skfuzzy + 1 simpful, mypy, and the
    # eight benchmark tests that need scikit-learn or matplotlib.
    assert skipped and int(skipped[1]) == 2 + 4 + 1 + 8, out[-3000:]
    for name in LIBRARIES:
        what, how = LIBRARIES[name]
        assert f'{name} is not installed (needed by {what}): {how}' in out, name


def test_a_workspace_without_them_collects_the_whole_suite(tmp_path):
    proc = _pytest_without(LIBRARIES, tmp_path, '--collect-only', 'test')
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert 'error' not in proc.stdout.strip().splitlines()[-1], proc.stdout[-3000:]


def test_the_table_names_only_libraries_the_tests_use():
    used = set()
    for path in TEST.rglob('*.py'):
        if path.name != 'test_optional.py':
            used |= set(re.findall(r"need\('(\w+)'\)", path.read_text()))
    assert used == set(LIBRARIES)
