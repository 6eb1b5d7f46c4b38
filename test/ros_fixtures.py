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
Shared helpers for the ROS tests.

Small fitted models, a private rclpy context with an in-process executor, the vision_msgs stand-in,
child-process environments. The fixtures built on them (model_files, vision_msgs_install, ros) are
in conftest.py.

Network safety: test/conftest.py has set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
and a test-specific ROS_DOMAIN_ID; child_env() passes them on.
"""

import json
import os
from pathlib import Path
import sys
import time

from fuzzy_yaw_ros import cli
import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE / 'vision_msgs_compat'))
import build as vision_msgs_build  # noqa: E402, I100  (test/vision_msgs_compat/build.py)

W, H = 640, 480
# How long a test waits for a child process's node to start and match (a loaded machine can
# take seconds to import rclpy): a bound on a wait for a condition, never a fixed sleep.
CHILD_START_S = 60.0


def child_env(extra=None, vision_msgs=None):
    """Environment for a child rclpy process: domain and localhost discovery kept."""
    env = dict(os.environ)
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert 0 <= int(env['ROS_DOMAIN_ID']) <= 101  # ROS 2's portable domain id range
    if vision_msgs is not None:
        env.update(vision_msgs_build.runtime_env(vision_msgs, base=env))
    env.update(extra or {})
    return env


class RosHarness:
    """A private rclpy Context with one executor; nodes added here spin together."""

    def __init__(self, args=None):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(args=args, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes = []

    def add(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def node(self, name='test_peer'):
        return self.add(self.rclpy.create_node(name, context=self.context))

    def spin_until(self, condition, timeout=5.0):
        """Spin until condition() is true; return whether it became true in time."""
        deadline = time.monotonic() + timeout
        while not condition():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            self.executor.spin_once(timeout_sec=min(0.05, remaining))
        return True

    def spin_for_idle(self, seconds=0.1):
        """Process whatever is pending for a short while (used before asserting 'nothing')."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)

    def close(self):
        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()
        self.context.try_shutdown()


def reliable_qos(depth=100):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)


class YawProbe:
    """Publishers into the node and a recorder of its yaw output, on one peer node."""

    def __init__(self, ros, detection_cls=None, detections_topic='detections',
                 roi_topic='detections/roi', info_topic='camera/camera_info',
                 yaw_topic='yaw_correction'):
        from sensor_msgs.msg import CameraInfo, RegionOfInterest
        from std_msgs.msg import Float64
        self.ros = ros
        self.peer = ros.node()
        self.yaws = []
        qos = reliable_qos()
        self.roi_pub = self.peer.create_publisher(RegionOfInterest, roi_topic, qos)
        self.info_pub = self.peer.create_publisher(CameraInfo, info_topic, qos)
        self.det_pub = (self.peer.create_publisher(detection_cls, detections_topic, qos)
                        if detection_cls else None)
        self.sub = self.peer.create_subscription(Float64, yaw_topic,
                                                 lambda m: self.yaws.append(m.data), qos)

    def wait_matched(self, pub, timeout=5.0):
        """Spin until the node matched `pub` and the yaw subscription (a child: CHILD_START_S)."""
        assert self.ros.spin_until(lambda: pub.get_subscription_count() > 0
                                   and self.sub.get_publisher_count() > 0, timeout), \
            f'the node matched no endpoints within {timeout:.0f} s'

    def camera_info(self, width=W, height=H):
        from sensor_msgs.msg import CameraInfo
        self.info_pub.publish(CameraInfo(width=width, height=height))

    def roi(self, x1, y1, x2, y2):
        from sensor_msgs.msg import RegionOfInterest
        self.roi_pub.publish(RegionOfInterest(x_offset=int(x1), y_offset=int(y1),
                                              width=int(x2 - x1), height=int(y2 - y1)))

    def expect(self, n, timeout=5.0):
        """Spin until n yaws in total have arrived; return them."""
        assert self.ros.spin_until(lambda: len(self.yaws) >= n, timeout), \
            f'got {len(self.yaws)} yaw messages, expected {n}'
        return list(self.yaws)

    def reload_model(self, node_name='yaw_node'):
        """Call the node's ~/reload_model service; return the Trigger response."""
        from std_srvs.srv import Trigger
        client = getattr(self, '_reload_client', None)
        if client is None:
            client = self._reload_client = self.peer.create_client(
                Trigger, f'/{node_name}/reload_model')
            assert self.ros.spin_until(client.service_is_ready)
        future = client.call_async(Trigger.Request())
        assert self.ros.spin_until(future.done)
        return future.result()

    def publish_until_answered(self, publish, timeout=20.0, period=0.1):
        """
        Across processes a best-effort subscriber may drop what arrives just after the match.

        Repeat the same message until one yaw comes back; return it.
        """
        import time
        deadline = time.monotonic() + timeout
        while not self.yaws and time.monotonic() < deadline:
            publish()
            self.ros.spin_until(lambda: bool(self.yaws), timeout=period)
        assert self.yaws, 'no yaw came back'
        return self.yaws[0]


def detection_array(boxes, classes=None, scores=None, stamp=(0, 0)):
    """Return a vision_msgs Detection2DArray (the built stand-in) from (x1, y1, x2, y2) boxes."""
    from vision_msgs.msg import Detection2D, Detection2DArray, ObjectHypothesisWithPose
    msg = Detection2DArray()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    for i, (x1, y1, x2, y2) in enumerate(boxes):
        det = Detection2D()
        det.bbox.center.position.x = (x1 + x2) / 2.0
        det.bbox.center.position.y = (y1 + y2) / 2.0
        det.bbox.size_x = float(x2 - x1)
        det.bbox.size_y = float(y2 - y1)
        hyp = ObjectHypothesisWithPose()
        hyp.hypothesis.class_id = classes[i] if classes else 'ugv'
        hyp.hypothesis.score = float(scores[i]) if scores else 0.9
        det.results.append(hyp)
        msg.detections.append(det)
    return msg


def offline_yaws_deg(model_path, boxes, width=W, height=H):
    """
    Return the offline tools' predictions (batch path) for (x1, y1, x2, y2) boxes.

    Model degrees.
    """
    from fuzzy_yaw_ros.core import box_features, load_model, model_inputs
    model = load_model(model_path)
    return model.predict(model_inputs(box_features(np.asarray(boxes, float), width, height)))


def offline_yaw_deg(model_path, box, width=W, height=H):
    """offline_yaws_deg for one box."""
    return float(offline_yaws_deg(model_path, [box], width, height)[0])


def diag_values(node):
    return {kv.key: kv.value for kv in node.diagnostics_status().values}


def stall(pid, seconds, stalls):
    """
    SIGSTOP process `pid` now and SIGCONT it `seconds` later (a thread added to `stalls`).

    Join the threads (resume) before the process is stopped or waited for: resume_first.
    """
    import signal
    import threading
    os.kill(pid, signal.SIGSTOP)
    timer = threading.Timer(seconds, os.kill, (pid, signal.SIGCONT))
    timer.start()
    stalls.append(timer)


def resume_first(stop, stalls):
    """Return `stop` that first waits for every stall in `stalls` to have resumed its process."""
    def stopping(*args, **kwargs):
        for timer in stalls:
            timer.join()
        return stop(*args, **kwargs)
    return stopping


def live_flight(tmp_path, argv):
    """
    Fly `argv` with --live; its results (and 'out': its folder).

    On fly's default simulated clock the node answers every frame at its flight time, and the
    flight waits for it, so the run does not depend on the machine's load: it is flown once.
    """
    out = tmp_path / 'live'
    assert cli.main(['fly', '--out', str(out), '--live'] + argv) == 0
    res = json.loads((out / 'results.json').read_text())
    for v in res['live'].values():
        if '--live-clock' not in argv:
            assert v['node_counters']['pacing']['clock'] == 'sim'
    res['out'] = str(out)
    return res
