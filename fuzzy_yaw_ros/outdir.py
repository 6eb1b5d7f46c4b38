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
Who owns an output directory: one rule for every command that writes one.

A command marks the folder it makes (MARKER) and replaces an --out only when it is empty or
carries its own marker, unless --force (docs/reliability.md, output directories).
"""

import json
import os

from . import __version__
from .atomic import atomic_write_text
from .errors import OutputDirError

MARKER = '.fuzzy-yaw-output.json'


def marker_text(command: str) -> str:
    """Return the marker file's content for `command` (e.g. 'benchmark')."""
    return json.dumps({'command': command, 'fuzzy_yaw_ros': __version__}) + '\n'


def write_marker(directory: str | os.PathLike[str], command: str) -> None:
    """Write the marker of `command` into `directory` (a staging directory, say)."""
    atomic_write_text(os.path.join(directory, MARKER), marker_text(command))


def owner(directory: str | os.PathLike[str]) -> str | None:
    """Return the command whose marker `directory` carries (None: no readable marker)."""
    try:
        with open(os.path.join(directory, MARKER), encoding='utf-8') as handle:
            found = json.load(handle)
    except (OSError, ValueError):
        return None
    command = found.get('command') if isinstance(found, dict) else None
    return command if isinstance(command, str) else None


def check_out_dir(out: str | os.PathLike[str], command: str, force: bool = False,
                  option: str = '--out', verb: str = 'replace') -> None:
    """
    Refuse an --out `command` may not replace: call it before any work.

    Allowed: a path that does not exist (its parent does), an empty directory,
    a directory with the marker of `command`, and, with force, any directory.
    `option` and `verb` only word the message (extract --out-dir adds to its folder).
    """
    if os.path.lexists(out):
        if not os.path.isdir(out) or os.path.islink(out):
            raise OutputDirError(f'{option} {out}: exists and is not a directory')
        if os.listdir(out) and not force:
            made_by = owner(out)
            if made_by != command:
                who = (f'a `fuzzy-yaw {made_by}` output' if made_by else
                       f"no {MARKER}: a user's or another tool's directory")
                article = 'an' if command[0] in 'aeiou' else 'a'
                does = verb.replace(' ', 's ', 1) if ' ' in verb else verb + 's'
                raise OutputDirError(f'{option} {out}: not {article} {command} output '
                                     f'({who}); refusing to {verb} it (--force {does} it)')
    parent = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(parent):
        raise OutputDirError(f'--out {out}: parent directory {parent} does not exist')
