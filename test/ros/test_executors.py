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

"""The node's executors: drain takes every ready message per wake-up; stock stays selectable."""

import os
import signal
import subprocess
import sys
import time

from fuzzy_yaw_ros import live
from fuzzy_yaw_ros.ros import executors
from fuzzy_yaw_ros.ros.executors import DrainExecutor, EXECUTORS, make_executor
import pytest
from ros_fixtures import child_env, CHILD_START_S, REPO, YawProbe


@pytest.fixture
def context():
    import rclpy
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    ctx.try_shutdown()


def _queued(context, n, executor_cls):
    """Publish n messages to a node's reliable subscription; return (executor, node, got)."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64
    node = rclpy.create_node('drain_probe', context=context)
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    got = []
    node.create_subscription(Float64, 'probe', lambda m: got.append(m.data), qos)
    pub = node.create_publisher(Float64, 'probe', qos)
    executor = executor_cls(context=context)
    executor.add_node(node)
    deadline = time.monotonic() + 10
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.01)
    for k in range(n):
        pub.publish(Float64(data=float(k)))
    time.sleep(0.5)  # all delivered to the subscription's queue
    return executor, node, got


@pytest.mark.parametrize('name', sorted(EXECUTORS))
def test_every_executor_delivers_every_message_in_order(context, name):
    executor, node, got = _queued(context, 20, EXECUTORS[name])
    deadline = time.monotonic() + 10
    while len(got) < 20 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    assert got == [float(k) for k in range(20)]
    executor.remove_node(node)
    node.destroy_node()


def test_drain_takes_every_ready_message_in_one_wake_up(context):
    executor, node, got = _queued(context, 20, DrainExecutor)
    executor.spin_once(timeout_sec=1.0)
    assert got == [float(k) for k in range(20)]  # the stock executor takes one per spin_once
    node.destroy_node()


def test_drain_takes_a_bounded_share_of_a_flood_and_serves_the_detections(context,
                                                                          monkeypatch):
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64
    monkeypatch.setattr(executors, 'MAX_TAKEN', 5)
    node = rclpy.create_node('flood_probe', context=context)
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    flood, detections = [], []
    node.create_subscription(Float64, 'flood', lambda m: flood.append(m.data), qos)  # first
    node.create_subscription(Float64, 'detections', lambda m: detections.append(m.data), qos)
    pubs = [node.create_publisher(Float64, topic, qos) for topic in ('flood', 'detections')]
    executor = DrainExecutor(context=context)
    executor.add_node(node)
    deadline = time.monotonic() + 10
    while min(p.get_subscription_count() for p in pubs) < 1 and time.monotonic() < deadline:
        time.sleep(0.01)
    for k in range(20):
        pubs[0].publish(Float64(data=float(k)))
    pubs[1].publish(Float64(data=1.0))
    time.sleep(0.5)  # all delivered to the subscriptions' queues
    executor.spin_once(timeout_sec=1.0)
    assert detections == [1.0] and flood == [0.0, 1.0, 2.0, 3.0, 4.0]
    for _ in range(10):
        executor.spin_once(timeout_sec=0.1)
    assert flood == [float(k) for k in range(20)]     # the rest at the next wake-ups
    node.destroy_node()


def test_drain_ends_as_shut_down_when_a_signal_stops_it_under_a_callback(context):
    """A signal's handler (rclpy's) shuts the context down, then a publish fails: no crash."""
    from rclpy.executors import ExternalShutdownException
    from std_msgs.msg import Float64
    executor, node, got = _queued(context, 3, DrainExecutor)
    out = node.create_publisher(Float64, 'answer', 10)

    def stopped_under(msg):
        got.append(msg.data)
        context.shutdown()                      # as the signal's handler does
        out.publish(Float64(data=msg.data))     # RCLError: the context is invalid
    next(iter(node.subscriptions)).callback = stopped_under
    with pytest.raises(ExternalShutdownException):
        executor.spin()
    assert got == [0.0]
    with pytest.raises(RuntimeError, match='context is invalid'):   # what the spin met
        out.publish(Float64(data=0.0))


def test_drain_passes_on_a_callbacks_runtime_error_while_running(context):
    executor, node, got = _queued(context, 3, DrainExecutor)

    def broken(msg):
        raise RuntimeError('a fault of the callback')
    next(iter(node.subscriptions)).callback = broken
    with pytest.raises(RuntimeError, match='a fault of the callback'):
        executor.spin_once(timeout_sec=1.0)
    assert context.ok()
    node.destroy_node()


def test_drain_runs_the_timers_on_time(context):
    """No wait outlasts the next timer's due time, and the timer runs at every other wake-up."""
    import rclpy
    node = rclpy.create_node('drain_timer', context=context)
    ticks = []
    node.create_timer(0.02, lambda: ticks.append(time.monotonic()))
    executor = DrainExecutor(context=context)
    executor.add_node(node)
    for _ in range(20):   # (rclpy's executor runs a due timer at every other spin_once)
        assert executor._timeout_ns() <= 20_000_000 < executors.MAX_WAIT_NS
        executor.spin_once()
    assert len(ticks) >= 10   # counted in wake-ups, not in seconds: the same at any load
    node.destroy_node()


def test_drain_asks_the_timers_once_per_wake_up(context, monkeypatch):
    """At 1 kHz every wake-up counts: the timers' deadlines are read once, then one clock read."""
    from rclpy.timer import Timer
    executor, node, got = _queued(context, 5, DrainExecutor)
    node.create_timer(10.0, lambda: None)
    node.create_timer(20.0, lambda: None)
    asked = []
    until = Timer.time_until_next_call
    monkeypatch.setattr(Timer, 'time_until_next_call', lambda t: asked.append(t) or until(t))
    monkeypatch.setattr(Timer, 'is_canceled', lambda t: pytest.fail('asked is_canceled'))
    executor.spin_once(timeout_sec=1.0)
    assert got == [float(k) for k in range(5)] and len(asked) == 2
    node.destroy_node()


def test_the_executor_is_a_node_parameter_and_the_stock_one_is_selectable(context):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    assert tuple(EXECUTORS) == live.SETTINGS['executor'].choices
    assert live.SETTINGS['executor'].default == 'drain'
    node = rclpy.create_node('pick', context=context)
    assert isinstance(make_executor(node), DrainExecutor)
    node.declare_parameter('executor', 'single')
    assert isinstance(make_executor(node), SingleThreadedExecutor)
    node.set_parameters([Parameter('executor', value='drain')])
    assert isinstance(make_executor(node), DrainExecutor)
    node.destroy_node()


@pytest.mark.parametrize('name', sorted(EXECUTORS))
def test_yaw_node_on_each_executor_stops_on_sigint(name, ros):
    ns = f'/sigint_{name}_{os.getpid()}'
    cmd = [sys.executable, '-m', 'fuzzy_yaw_ros.ros.yaw_node', '--ros-args', '-r', f'__ns:={ns}',
           '-p', f'model_path:={REPO / "params" / "sugeno.json"}', '-p', 'detection_type:=roi',
           '-p', 'image_width:=640', '-p', 'image_height:=480', '-p', f'executor:={name}']
    child = subprocess.Popen(cmd, env=child_env(), stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True)
    try:
        # Spinning: it answers (a fixed wait could end while a loaded machine still imports,
        # where a SIGINT is a KeyboardInterrupt, not the executor's stop).
        probe = YawProbe(ros, roi_topic=f'{ns}/detections/roi', yaw_topic=f'{ns}/yaw_correction')
        assert ros.spin_until(lambda: child.poll() is not None or (
            probe.roi_pub.get_subscription_count() > 0
            and probe.sub.get_publisher_count() > 0), CHILD_START_S), 'the node never matched'
        assert child.poll() is None, child.communicate()[0]
        probe.publish_until_answered(lambda: probe.roi(300, 180, 380, 300), CHILD_START_S)
        child.send_signal(signal.SIGINT)
        out, _ = child.communicate(timeout=20)
    finally:
        if child.poll() is None:
            child.kill()
            child.communicate()
    assert child.returncode == 0, out
    assert 'Traceback' not in out, out
