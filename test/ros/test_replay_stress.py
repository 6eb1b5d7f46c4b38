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
The demo's replay of the shipped sample on a loaded machine: nothing lost, nothing misaligned.

Two CPU burners (child processes, bounded in time, stopped at the end) load
both cores while the sample goes through a yaw_node child process exactly as
scripts/demo.sh runs it. Every planned frame must get its answer, every answer
must equal the offline model's, and the output must be the one the docs show.
"""

import csv
import re
import subprocess
import sys

from ros_fixtures import child_env, REPO, vision_msgs_build

BURN_S = 180  # an upper bound: the burners are stopped as soon as the replay ends
BURNER = ('import time\nend = time.monotonic() + float(__import__("sys").argv[1])\n'
          'while time.monotonic() < end:\n    pass\n')


def _demo_block():
    """Return the demo output the docs show (README, else docs/): its fenced lines."""
    for path in [REPO / 'README.md', *sorted((REPO / 'docs').glob('*.md'))]:
        block = None
        for line in path.read_text().splitlines():
            if line.startswith('```'):
                if block and block[0].startswith('replay of bags/sample_arena through '):
                    return block
                block = [] if block is None else None
            elif block is not None:
                block.append(line)
    raise AssertionError('no demo output (a block starting "replay of bags/sample_arena") '
                         'in README.md or docs/')


def _timeless(lines):
    """Return the lines without what changes from run to run: pid, checkout path, timings."""
    subs = [(r'_replay_\d+', '_replay_PID'), (r'model \S*/params/', 'model params/'),
            (r'in [\d.]+ s \(\d+ detections/s', 'in T s (R detections/s'),
            (r'p50 [\d.]+ us p99 [\d.]+ us', 'p50 L us p99 L us')]
    out = []
    for line in lines:
        for pattern, text in subs:
            line = re.sub(pattern, text, line)
        out.append(line)
    return out


def test_the_demo_replay_under_load_loses_nothing_and_matches_the_docs(vision_msgs_install,
                                                                       tf2_msgs_install,
                                                                       tmp_path):
    # The demo sends the recording's /tf_static to the node (scripts/demo.sh builds tf2_msgs):
    # the child gets it here too, whichever tests ran before this one.
    env = child_env(vision_msgs=vision_msgs_install)
    if tf2_msgs_install is not None:
        env.update(vision_msgs_build.runtime_env(tf2_msgs_install, base=env))
    yaws = tmp_path / 'yaws.csv'
    burners = [subprocess.Popen([sys.executable, '-c', BURNER, str(BURN_S)])
               for _ in range(2)]
    try:
        proc = subprocess.run([sys.executable, '-m', 'fuzzy_yaw_ros', 'replay',
                               'bags/sample_arena', '--yaws', str(yaws)], cwd=REPO,
                              env=env,
                              capture_output=True, text=True, timeout=BURN_S)
        loaded = all(b.poll() is None for b in burners)
    finally:
        for b in burners:
            b.kill()
            b.wait()
    assert loaded, 'a CPU burner ended before the replay did'
    assert proc.returncode == 0, proc.stdout + proc.stderr
    with open(yaws, newline='') as handle:
        rows = list(csv.DictReader(handle))
    assert rows and all(r['yaw_live_deg'] for r in rows)   # every frame got its answer
    assert max(abs(float(r['yaw_live_deg']) - float(r['yaw_offline_deg']))
               for r in rows) <= 1e-9
    assert _timeless(proc.stdout.splitlines()) == _timeless(_demo_block())
