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

ament_copyright is not on the package index (ament_flake8 and ament_pep257 are),
so without it the same rule is checked here: every Python and CMake source file
starts with a copyright line and the Apache-2.0 notice that package.xml and
LICENSE declare.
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
COPYRIGHT = re.compile(r'^# Copyright (\d{4})(-\d{4})? \S.*$', re.M)
NOTICE = ('# Licensed under the Apache License, Version 2.0 (the "License");\n'
          '# you may not use this file except in compliance with the License.\n')


def sources():
    for path in sorted(REPO.rglob('*')):
        parts = path.relative_to(REPO).parts
        if any(p.startswith(('.', '_')) and p != '__init__.py' for p in parts):
            continue
        if path.suffix == '.py' or path.name == 'CMakeLists.txt':
            yield path


@pytest.mark.copyright
@pytest.mark.linter
def test_copyright():
    if main is not None:
        rc = main(argv=['.', 'test'])
        assert rc == 0, 'Found errors'
        return
    missing = [str(p.relative_to(REPO)) for p in sources()
               if not (COPYRIGHT.search(p.read_text()[:400]) and NOTICE in p.read_text()[:1200])]
    assert missing == []
    assert 'Apache License' in (REPO / 'LICENSE').read_text()
    license_tag = ET.parse(REPO / 'package.xml').getroot().findtext('license')
    assert license_tag == 'Apache-2.0'
