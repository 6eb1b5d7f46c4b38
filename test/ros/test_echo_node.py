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

"""bench/echo_node.py, the benches' latency floor: it answers, and ends quietly when stopped."""

import signal
import subprocess
import sys

import pytest
from ros_fixtures import child_env, reliable_qos, REPO


@pytest.mark.parametrize('executor,stop', [('single', signal.SIGTERM), ('drain', signal.SIGTERM),
                                           ('drain', signal.SIGINT)])
def test_the_echo_node_answers_and_ends_quietly_on_sigint_and_sigterm(ros, executor, stop):
    from sensor_msgs.msg import RegionOfInterest
    from std_msgs.msg import Float64
    peer = ros.node('echo_probe')
    pub = peer.create_publisher(RegionOfInterest, 'detections/roi', reliable_qos())
    got = []
    peer.create_subscription(Float64, 'yaw_correction', got.append, reliable_qos())
    child = subprocess.Popen(
        [sys.executable, str(REPO / 'bench' / 'echo_node.py'), '--executor', executor],
        env=child_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        # a background child of a non-interactive shell inherits SIGINT ignored: not here
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        assert ros.spin_until(lambda: pub.get_subscription_count() > 0
                              and peer.count_publishers('yaw_correction') > 0, 30.0)
        assert ros.spin_until(lambda: (pub.publish(RegionOfInterest()) or True) and got, 10.0)
        for _ in range(300):         # stopped while it answers a stream (a take, a publish)
            pub.publish(RegionOfInterest())
        child.send_signal(stop)
        out, _ = child.communicate(timeout=20)
    finally:
        if child.poll() is None:
            child.kill()
            child.communicate()
    assert child.returncode == 0 and 'Traceback' not in out and 'Exception' not in out, out
