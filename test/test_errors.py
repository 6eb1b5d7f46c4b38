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

"""Every error class of the package lives in fuzzy_yaw_ros/errors.py, under FuzzyYawError."""

import ast
import inspect
from pathlib import Path

from fuzzy_yaw_ros import errors
from fuzzy_yaw_ros.errors import FuzzyYawError

PACKAGE = Path(__file__).resolve().parents[1] / 'fuzzy_yaw_ros'


def error_classes_outside(package, home='errors.py'):
    """
    Return ['path:line Name'] of the exception classes defined outside `home`.

    From the source (nothing is imported): classes named *Error or deriving
    from a name ending in Error or error (ValueError, struct.error, ...).
    Control-flow exceptions that are no error (cli.Terminated, a
    KeyboardInterrupt; mcap_scan's private _Cut) may live with their code.
    """
    found = []
    for path in sorted(package.rglob('*.py')):
        if path.relative_to(package).as_posix() == home:
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
            if not isinstance(node, ast.ClassDef):
                continue
            bases = {b.id if isinstance(b, ast.Name) else getattr(b, 'attr', '')
                     for b in node.bases}
            if node.name.endswith('Error') or any(b.endswith(('Error', 'error'))
                                                  for b in bases):
                found.append(f'{path.relative_to(package)}:{node.lineno} {node.name}')
    return found


def test_no_error_class_outside_errors_py():
    assert error_classes_outside(PACKAGE) == []


def test_the_check_finds_an_error_class_elsewhere(tmp_path):
    (tmp_path / 'errors.py').write_text('class GoodError(ValueError):\n    pass\n')
    (tmp_path / 'sub').mkdir()
    (tmp_path / 'sub' / 'mod.py').write_text(
        'import struct\n\n\nclass OddError(ValueError):\n    pass\n\n\n'
        'class Stop(Exception):\n    pass\n\n\nclass Bad(struct.error):\n    pass\n\n\n'
        'class Fine:\n    pass\n')
    assert error_classes_outside(tmp_path) == ['sub/mod.py:4 OddError', 'sub/mod.py:12 Bad']


def test_every_error_class_derives_from_the_one_base():
    classes = [obj for _, obj in inspect.getmembers(errors, inspect.isclass)
               if issubclass(obj, BaseException) and obj.__module__ == errors.__name__]
    assert len(classes) >= 10
    assert [c.__name__ for c in classes if not issubclass(c, FuzzyYawError)] == []
    for name in ('InflateError', 'LiveFlightError', 'DecodeError', 'NotFittedError'):
        assert issubclass(getattr(errors, name), FuzzyYawError)
