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
A plain subscriber on yaw_correction_stamped for bench/soak.py --stamped-subscriber.

Reliable, depth 1000, the stock executor, in its own process (as a controller or a
recorder would take the stamped output). stdout: 'ready' once started, 'received' at its
first message (the node matched it: it publishes the stamped yaw only while matched), and
on SIGUSR1 the count starts anew, then 'counting' (the soak begins only after it). On
SIGTERM or SIGINT it prints one JSON line: the messages received since, the seconds and
its CPU share of a core over them.
"""

import json
import os
import resource
import signal
import time

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import rclpy  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402


def main():
    from fuzzy_yaw_ros.msgtypes import message_class, YAW_STAMPED
    rclpy.init()
    node = rclpy.create_node('stamped_subscriber')
    received = [0]

    def count(_msg):
        received[0] += 1
    print('ready', flush=True)
    # A subscriber discovered late (as on a loaded machine), for the soak's test.
    time.sleep(float(os.environ.get('STAMPED_SUBSCRIBER_LATE_S', '0')))
    node.create_subscription(message_class(YAW_STAMPED), 'yaw_correction_stamped', count,
                             QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    stop = []
    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, lambda *_: stop.append(1))
    t0, r0 = time.monotonic(), resource.getrusage(resource.RUSAGE_SELF)
    restart = []   # set by SIGUSR1; the count restarts between two callbacks, not inside one
    signal.signal(signal.SIGUSR1, lambda *_: restart.append(1))
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    announced = False
    while not stop:
        executor.spin_once(timeout_sec=0.1)
        if received[0] and not announced:
            print('received', flush=True)
            announced = True
        if restart:
            restart.clear()
            received[0], t0 = 0, time.monotonic()
            r0 = resource.getrusage(resource.RUSAGE_SELF)
            print('counting', flush=True)
    r1, seconds = resource.getrusage(resource.RUSAGE_SELF), time.monotonic() - t0
    cpu = r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime
    print(json.dumps({'received': received[0], 'seconds': round(seconds, 1),
                      'cpu_pct': round(100.0 * cpu / seconds, 1)}), flush=True)


if __name__ == '__main__':
    main()
