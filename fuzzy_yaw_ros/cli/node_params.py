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

"""`--node-param NAME=VALUE` (fly, replay): node settings from the command line, checked."""

from typing import Any, Iterable, Sequence

from ..errors import SettingsError
from ..live import check_setting, SETTINGS


def node_overrides(items: Iterable[str], allowed: Sequence[str],
                   what: str = 'a node setting here') -> dict[str, Any]:
    """
    Return {name: value} of NAME=VALUE items, each a live setting in `allowed`, checked.

    A bad item is a SettingsError naming the option, the setting and why; `what` says
    which settings the command takes (its message when a name is not allowed).
    """
    overrides: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition('=')
        if not sep:
            raise SettingsError(f'--node-param {item!r}: expected NAME=VALUE')
        if name not in allowed:
            raise SettingsError(f'--node-param {name}: not {what} (one of '
                                f'{", ".join(allowed)})')
        setting = SETTINGS[name]
        try:
            value = _setting_value(setting.default, text)
        except ValueError:
            raise SettingsError(f'--node-param {name}: {text!r} is not a '
                                f'{type(setting.default).__name__}') from None
        problem = check_setting(name, value)
        bounds = setting.float_range or setting.int_range
        if problem is None and bounds and not bounds[0] <= value <= bounds[1]:
            problem = f'{value!r} is outside [{bounds[0]}, {bounds[1]}]'
        if problem:
            raise SettingsError(f'--node-param {name}: {problem}')
        overrides[name] = value
    return overrides


def _setting_value(default, text):
    """Parse `text` as the type of `default` (a bool: true/false, as ROS parameters)."""
    if isinstance(default, bool):
        if text.strip().lower() not in ('true', 'false'):
            raise ValueError(text)
        return text.strip().lower() == 'true'
    return type(default)(text)
