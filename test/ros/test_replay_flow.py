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
Replay's flow control against a node starved on purpose: nothing it sends can overflow.

A long run of frames without a target expects no answer, so only the node's own count of
what it received (its diagnostics' messages_in) tells replay how far it may run ahead.
"""

import re
import time

from fuzzy_yaw_ros import cli

RUN = 1500     # frames without a target: more than the node's reliable input depth (1000)
STARVE_S = 2.5


def _recording(path):
    from bagkit import camera_info, detection_array, NS, T0, write_bag
    period = NS // 30
    msgs = [('/camera/camera_info', T0, camera_info(T0))]
    for i in range(1, 30 + RUN + 30 + 1):
        stamp = T0 + i * period
        target = i <= 30 or i > 30 + RUN
        box = ('ugv' if target else 'person', 0.9, 200.0 + i % 50, 240.0, 80.0, 60.0)
        msgs.append(('/detections', stamp + 1, detection_array(stamp, [box])))
    return write_bag(path, msgs)


def test_replay_against_a_starved_node_sends_no_more_than_it_can_hold(
        tmp_path, vision_msgs_install, monkeypatch, capsys):
    from fuzzy_yaw_ros.ros import yaw_node
    bag, model = _recording(tmp_path / 'gap'), tmp_path / 'sugeno.json'
    assert cli.main(['simulate', '--out', str(tmp_path / 'sim'), '--seconds', '3',
                     '--seed', '3']) == 0
    assert cli.main(['fit', str(tmp_path / 'sim'), '--model', 'sugeno', '--out',
                     str(model)]) == 0
    capsys.readouterr()
    on_detections = yaw_node.YawNode._on_detections
    calls = {'n': 0}

    def starved(self, msg):    # the node's executor stops for STARVE_S at the first frame
        calls['n'] += 1        # without a target, as a loaded machine can stop it
        if calls['n'] == 31:
            time.sleep(STARVE_S)
        on_detections(self, msg)
    monkeypatch.setattr(yaw_node.YawNode, '_on_detections', starved)
    assert cli.main(['replay', str(bag), '--model', str(model), '--in-process']) == 0
    out = capsys.readouterr().out
    n = 30 + RUN + 30
    assert f'({n} Detection2DArray (raw, as recorded)' in out, out
    assert re.search(rf'node: received {n}, accepted 60\b', out), out
    assert 'messages out: 60 yaw_correction_stamped (expected 60' in out, out
