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


"""bench/soak.py --stamped-subscriber counts every stamped yaw of the soak, from the match on."""

import json
import subprocess
import sys

from ros_fixtures import child_env, REPO


def test_the_stamped_subscriber_counts_the_whole_soak(tmp_path):
    """
    The soak starts once the node publishes to the subscriber and its count restarted.

    The subscriber subscribes 3 s late (a discovery as slow as on a loaded machine): a
    soak that only waited a fixed second missed the messages before the node matched it.
    """
    out = tmp_path / 'soak.json'
    proc = subprocess.run(
        [sys.executable, str(REPO / 'bench' / 'soak.py'), '--rate', '200', '--minutes', '0.05',
         '--window', '1', '--stamped-subscriber', '--figure', '', '--json', str(out)],
        env=child_env({'STAMPED_SUBSCRIBER_LATE_S': '3'}), cwd=REPO, capture_output=True,
        text=True, timeout=180)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    summary = json.loads(out.read_text())['summary']
    assert summary['sent'] == 600 and summary['lost'] == 0, summary
    assert summary['stamped_subscriber']['received'] == summary['sent'], summary
