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

"""Typed, path-naming access to the fields of a model file, and the rule-table checks."""

from typing import Any, NoReturn, Sequence

from .features import MODEL_INPUTS
from .rules import antecedent_names, N_RULES
from ..errors import ModelFileError

# No fit comes near this (the shipped models' largest number is about 200); a
# coefficient near the float range makes ordinary inputs overflow to an infinite
# yaw (s * aspect_ratio), one up to this cannot (aspect ratios stop at 1e9).
MAX_MAGNITUDE = 1e200


class FieldReader:
    """Typed access to nested fields with errors that name the field path."""

    def __init__(self, source):
        self.source = source

    def fail(self, path: str, what: str) -> NoReturn:
        """Raise ModelFileError naming the file and the field path."""
        raise ModelFileError(f"{self.source}: field '{path}': {what}")

    def get(self, d: dict[str, Any], path: str, kind: str, base: str | None = None) -> Any:
        """d[path] checked as `kind`; `base` is d's own path, for the messages."""
        obj = d
        walked = [base] if base else []
        for key in path.split('.'):
            if not isinstance(obj, dict):
                self.fail('.'.join(walked), 'expected an object')
            walked.append(key)
            if key not in obj:
                self.fail('.'.join(walked), 'missing')
            obj = obj[key]
        return self.check(obj, '.'.join(walked), kind)

    def check(self, value: Any, path: str, kind: str) -> Any:
        """Return `value` checked as `kind` ('number', 'int', 'str', 'dict', 'list')."""
        if kind == 'number':
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not abs(value) <= MAX_MAGNITUDE:
                self.fail(path, f'expected a finite number (magnitude <= {MAX_MAGNITUDE:g}), '
                          f'got {value!r:.60}')
            return float(value)
        if kind == 'int':
            if isinstance(value, bool) or not isinstance(value, int):
                self.fail(path, f'expected an integer, got {value!r:.60}')
            return value
        if kind == 'str':
            if not isinstance(value, str):
                self.fail(path, f'expected a string, got {value!r:.60}')
            return value
        if kind == 'dict':
            if not isinstance(value, dict):
                self.fail(path, f'expected an object, got {type(value).__name__}')
            return value
        if kind == 'list':
            if not isinstance(value, list):
                self.fail(path, f'expected a list, got {type(value).__name__}')
            return value
        raise AssertionError(kind)


def rule_head(i: int, inputs: tuple[str, str, str] = MODEL_INPUTS) -> dict[str, Any]:
    """Return the number and antecedent of rule i, as a model file lists them."""
    return {'rule': i + 1, 'antecedent': dict(zip(inputs, antecedent_names(i)))}


def check_rules(r: FieldReader, rules: Sequence[dict[str, Any]], base: str,
                inputs: tuple[str, str, str] = MODEL_INPUTS) -> Any:
    """Return the 27 rules of a file's list at `base`, checked for table order and antecedents."""
    if len(rules) != N_RULES:
        r.fail(base, f'expected {N_RULES} rules, got {len(rules)}')
    for i, rule in enumerate(rules):
        path = f'{base}[{i}]'
        r.check(rule, path, 'dict')
        if r.get(rule, 'rule', 'int', path) != i + 1:
            r.fail(f'{path}.rule', f'expected {i + 1} (rules are in table order)')
        ante = r.get(rule, 'antecedent', 'dict', path)
        if ante != dict(zip(inputs, antecedent_names(i))):
            r.fail(f'{path}.antecedent', f'expected {dict(zip(inputs, antecedent_names(i)))}')
    return rules
