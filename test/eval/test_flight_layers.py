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

"""The flight's layers: eval/ never imports ros/ (the CLI hands `fly` its --live flight)."""

import ast
from pathlib import Path

from fuzzy_yaw_ros import cli
from fuzzy_yaw_ros.cli import fly
from fuzzy_yaw_ros.errors import SettingsError
from fuzzy_yaw_ros.live import default_model_path, PAPER_MODEL
import pytest

PACKAGE = Path(__file__).resolve().parents[2] / 'fuzzy_yaw_ros'


def _imported_modules(path):
    """Every module a file imports, anywhere in it (functions too), as absolute names."""
    parts = path.relative_to(PACKAGE.parent).with_suffix('').parts
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = list(parts[:len(parts) - node.level]) if node.level else []
            mod = '.'.join(base + ([node.module] if node.module else []))
            out.add(mod)
            out.update(f'{mod}.{a.name}' for a in node.names)
    return out


def test_eval_never_imports_ros_not_even_inside_a_function():
    offenders = {str(p.relative_to(PACKAGE)): sorted(m for m in _imported_modules(p)
                                                     if m.startswith('fuzzy_yaw_ros.ros'))
                 for p in sorted((PACKAGE / 'eval').glob('*.py'))}
    assert {k: v for k, v in offenders.items() if v} == {}


def test_the_cli_registers_fly_with_its_live_flight():
    args = cli.build_parser().parse_args(['fly', '--out', 'x', '--live'])
    assert args.func.keywords['live_flyer'] is not None


def test_eval_fly_alone_refuses_live_instead_of_importing_ros(tmp_path):
    import argparse
    sub = argparse.ArgumentParser().add_subparsers()
    fly.register(sub)
    args = sub.choices['fly'].parse_args(['--out', str(tmp_path / 'o'), '--live',
                                          '--model', str(default_model_path(PAPER_MODEL))])
    with pytest.raises(SettingsError, match='--live needs the ROS layer'):
        args.func(args)
