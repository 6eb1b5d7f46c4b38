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
The repository stands alone: nothing in it points at files a user does not have.

A fresh clone has nothing beside it, so a README line, a --help text, a docstring
or a test that names a sibling directory or a team document outside the
repository is a dead reference (or, for a test, a failure on someone else's
machine). Markdown links must resolve to files inside the repository.
"""

import os
from pathlib import Path
import re
import subprocess

import pytest

ROOT = Path(__file__).resolve().parents[1]
# Built from pieces so that this file does not match itself.
OUTSIDE = [
    re.compile(re.escape('..' + '/shared')),
    re.compile(r"parents\[[2-9]\]\s*/\s*'" + 'shared'),
    re.compile(re.escape('DESIGN' + '.md')),
    re.compile(re.escape('DEVELOPERS' + '.md')),
]
# Generated or installed trees that are not part of the repository.
NOT_OURS = {'.git', '.venv', '.venv-noble', '.cache', 'build', 'install', 'log', '__pycache__',
            '.pytest_cache', '.hypothesis'}
LINK = re.compile(r'!?\[[^\]]*\]\(([^)\s]+)\)')


def _tracked_files():
    try:
        out = subprocess.run(['git', 'ls-files', '-z'], cwd=ROOT, capture_output=True,
                             check=True).stdout
        names = [n for n in out.decode().split('\0') if n]
    except (OSError, subprocess.CalledProcessError):  # a source tree without git
        names = []
        for base, dirs, files in os.walk(ROOT):
            dirs[:] = [d for d in dirs if d not in NOT_OURS and not d.endswith('.egg-info')]
            names += [os.path.relpath(os.path.join(base, f), ROOT) for f in files]
    return [ROOT / n for n in names if (ROOT / n).is_file()]


def _text(path):
    data = path.read_bytes()
    if b'\0' in data:
        return None
    try:
        return data.decode('utf-8')
    except UnicodeDecodeError:
        return None


def test_the_file_list_is_the_repository():
    names = {p.relative_to(ROOT).as_posix() for p in _tracked_files()}
    assert {'README.md', 'setup.py', 'docs/conventions.md',
            'test/real_bags/README.md'} <= names


def test_nothing_points_outside_the_repository():
    hits = []
    for path in _tracked_files():
        text = _text(path)
        if text is None:
            continue
        for lineno, line in enumerate(text.splitlines(), 1):
            if any(p.search(line) for p in OUTSIDE):
                hits.append(f'{path.relative_to(ROOT)}:{lineno}: {line.strip()}')
    assert not hits, 'references outside the repository:\n' + '\n'.join(hits)


def _markdown_files():
    return [p for p in _tracked_files() if p.suffix == '.md']


@pytest.mark.parametrize('md', _markdown_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_markdown_links_resolve_inside_the_repository(md):
    bad = []
    for target in LINK.findall(md.read_text(encoding='utf-8')):
        if re.match(r'[a-z][a-z0-9+.-]*:', target) or target.startswith('#'):
            continue  # a web address or an anchor on the same page
        path = (md.parent / target.split('#', 1)[0]).resolve()
        if ROOT not in path.parents and path != ROOT:
            bad.append(f'{target} (outside the repository)')
        elif not path.exists():
            bad.append(f'{target} (no such file)')
    assert not bad, f'{md.relative_to(ROOT)}: ' + ', '.join(bad)
