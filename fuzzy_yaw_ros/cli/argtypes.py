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
Command-line argument helpers: a bad number or path is refused before any input is read.

The number types are argparse `type=`s (ArgumentTypeError: one line, status 2); paths() names
a command's inputs and outputs for cli.app.main's atomic.check_outputs.
"""

import argparse
import math
import shlex
from typing import Any, Iterable


def _number(text, kind=float):
    try:
        value = kind(text)
    except (TypeError, ValueError, OverflowError):
        raise argparse.ArgumentTypeError(
            f'expected {"an integer" if kind is int else "a number"}, got {text!r}') from None
    if kind is float and not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'must be a finite number, got {text!r}')
    return value


def finite(text: str) -> float:
    """Return any finite float."""
    return _number(text)


def positive(text: str) -> float:
    """Return a finite float > 0."""
    value = _number(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f'must be > 0, got {text}')
    return value


def non_negative(text: str) -> float:
    """Return a finite float >= 0."""
    value = _number(text)
    if not value >= 0:
        raise argparse.ArgumentTypeError(f'must be >= 0, got {text}')
    return value


def unit_interval(text: str) -> float:
    """Return a float in [0, 1] (scores)."""
    value = _number(text)
    if not 0 <= value <= 1:
        raise argparse.ArgumentTypeError(f'must be in [0, 1], got {text}')
    return value


def open_fraction(text: str) -> float:
    """Return a float strictly between 0 and 1 (a split's train fraction)."""
    value = _number(text)
    if not 0 < value < 1:
        raise argparse.ArgumentTypeError(f'must be strictly between 0 and 1, got {text}')
    return value


def seed(text: str) -> int:
    """Return an integer >= 0 (numpy's generators take no negative seeds)."""
    value = _number(text, int)
    if value < 0:
        raise argparse.ArgumentTypeError(f'must be an integer >= 0, got {text}')
    return value


def count(text: str) -> int:
    """Return an integer >= 1."""
    value = _number(text, int)
    if value < 1:
        raise argparse.ArgumentTypeError(f'must be an integer >= 1, got {text}')
    return value


def paths(inputs: Iterable[str], outputs: Iterable[str],
          directories: Iterable[str] = ()) -> dict[str, tuple[str, ...]]:
    """Return set_defaults() keywords naming a command's input and output arguments."""
    return {'input_args': tuple(inputs), 'output_args': tuple(outputs),
            'output_dirs': tuple(directories)}


def recorded_command(args: argparse.Namespace, drop: Iterable[str] = ('--out',)) -> str:
    """
    Return the command line as given ('fuzzy-yaw fit ...'), for provenance.

    Every option that shaped the result is kept (an option rebuilt by hand gets
    forgotten); where the result was written (`drop`) is not part of it.
    """
    words: list[str] = []
    skip = False
    for word in args.command_line:
        if skip:
            skip = False
            continue
        if word.split('=', 1)[0] in drop:
            skip = '=' not in word
            continue
        words.append(word)
    return shlex.join(['fuzzy-yaw', *words])


def _shown(value):
    return format(value, '.12g') if isinstance(value, float) else str(value)


def name_defaults(parser: Any) -> None:
    """Say each option's default in its --help text, unless the text does already."""
    for action in parser._actions:
        default = action.default
        if (not action.option_strings or action.nargs == 0 or 'default' in (action.help or '')
                or action.help == argparse.SUPPRESS
                or default is None or default is False or default == argparse.SUPPRESS
                or (isinstance(default, (tuple, list)) and not default)):
            continue
        shown = ' '.join(map(_shown, default)) if isinstance(default, (tuple, list)) \
            else _shown(default)
        text = f'(default: {shown})'.replace('%', '%%')
        action.help = f'{action.help} {text}' if action.help else text


def add_force_argument(parser: argparse.ArgumentParser, option: str = '--out',
                       verb: str = 'replace') -> None:
    """Add --force, the one way past outdir.check_out_dir's refusal."""
    parser.add_argument('--force', action='store_true',
                        help=f'{verb} {option} even if another command or a user made it')
