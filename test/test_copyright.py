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
ament_copyright's check, as `ros2 pkg create` generates it.

Where ament_copyright is installed (a ROS machine: colcon test) it runs. It is not on the
package index, so elsewhere its rule runs here with its own apache2 templates
(test/ament_copyright_templates): every source file's header, LICENSE and CONTRIBUTING.md
must contain the template's text, sections in order, whitespace aside; a missing
CONTRIBUTING.md or a LICENSE of another wording fails, as `colcon test` did.
"""

from pathlib import Path
import re
import xml.etree.ElementTree as ET

import pytest

try:
    from ament_copyright.main import main
except ImportError:
    main = None

REPO = Path(__file__).resolve().parents[1]
TEMPLATES = Path(__file__).resolve().parent / 'ament_copyright_templates'
COPYRIGHT = re.compile(r'^# Copyright (\d{4})(-\d{4})? \S.*$', re.M)


def sources():
    for path in sorted(REPO.rglob('*')):
        parts = path.relative_to(REPO).parts
        if any(p.startswith(('.', '_')) and p != '__init__.py' for p in parts):
            continue
        if path.suffix == '.py' or path.name == 'CMakeLists.txt':
            yield path


def matches(template_name, content):
    """ament_copyright's identify_license: the template's sections appear in order."""
    def flat(text):
        return ' '.join(text.split())
    text, last = flat(content), -1
    for section in re.split(r'\{copyright_holder\}|\{copyright\}',
                            flat((TEMPLATES / template_name).read_text())):
        index = text.find(section.strip())
        if index == -1 or index <= last:
            return False
        last = index
    return True


def comment_block(path):
    """Return a file's first comment block, '# ' taken off (what ament_copyright reads)."""
    lines = []
    for line in path.read_text().splitlines():
        if line.startswith('#!') or line.startswith('# -*-'):
            continue
        if not line.startswith('#'):
            if lines:
                break
            continue
        lines.append(line[2:] if line.startswith('# ') else line[1:])
    return '\n'.join(lines)


@pytest.mark.copyright
@pytest.mark.linter
def test_copyright():
    if main is not None:
        rc = main(argv=['.', 'test'])
        assert rc == 0, 'Found errors'
        return
    bad = [str(p.relative_to(REPO)) for p in sources()
           if not (COPYRIGHT.search(p.read_text()[:400])
                   and matches('apache2_header.txt', comment_block(p)))]
    assert bad == []
    assert matches('apache2_license.txt', (REPO / 'LICENSE').read_text()), \
        'LICENSE is not the Apache-2.0 text ament_copyright knows'
    assert (REPO / 'CONTRIBUTING.md').is_file(), 'ament_copyright: CONTRIBUTING.md: file not found'
    assert matches('apache2_contributing.txt', (REPO / 'CONTRIBUTING.md').read_text())
    license_tag = ET.parse(REPO / 'package.xml').getroot().findtext('license')
    assert license_tag == 'Apache-2.0'


def test_the_rule_fails_what_ament_copyright_fails(tmp_path):
    """The https LICENSE wording and a header without the notice are not apache2 to it."""
    license_text = (REPO / 'LICENSE').read_text()
    assert not matches('apache2_license.txt', license_text.replace(
        'http://www.apache.org/licenses/\n', 'http://www.apache.org/licenses/LICENSE-2.0\n', 1))
    source = tmp_path / 'x.py'
    source.write_text('# Copyright 2026 someone\n# All rights reserved.\n')
    assert not matches('apache2_header.txt', comment_block(source))
    source.write_text((REPO / 'setup.py').read_text())
    assert matches('apache2_header.txt', comment_block(source))
