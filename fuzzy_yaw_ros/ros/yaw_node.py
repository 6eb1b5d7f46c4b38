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
`yaw_node`: bounding boxes in, yaw correction (and its std) out, with the offline core.

The node is wiring: messages become calls of the live pipeline (fuzzy_yaw_ros.live: target
choice, stamp order, output shaping, target loss, every counter) and its results messages,
parameters and diagnostics. Endpoints, QoS and parameters: docs/node.md (generated from
node_interface.py). Faults (test/ros/test_node_faults.py): clock jumps are counted and the
target timeout runs on the steady clock (or the node's: target_timeout_clock); a new CameraInfo
size applies from the next frame, a zero size is counted and ignored; a failed model reload
keeps the model in service; every callback is guarded (node_support.CallbackGuard): an
exception is counted per cause, logged once, and the node goes on with the next message.
"""

import importlib
import math
import sys
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType, JumpThreshold
from rclpy.duration import Duration
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from .mount_io import MountWiring
from .node_support import (CallbackGuard, descriptor, load_node_model, other_type_text, spin,
                           WAITING_FOR_CAMERA, wrong_class_text)
from .outputs import NodeOutputs
from .prediction_io import PredictionWiring
from ..core.selection import WRONG_CLASS
from ..detection_types import (candidates_from_roi, DETECTIONS_TOPIC,  # noqa: F401 (endpoints)
                               REGISTRY, ROI_TOPIC)
from ..errors import StartupError
from ..live import (check_setting, convention_text, DETECTION_MSGTYPES, LivePipeline,
                    NO_INTRINSICS, RELIABLE_INPUT_DEPTH, SETTINGS)
from ..msgtypes import HOW_TO_GET, message_class, package_and_name
from ..msgtypes import OUTPUT_DEPTH, YAW_STAMPED
from ..node_interface import CAMERA_INFO_TOPIC, YAW_STAMPED_TOPIC, YAW_STD_TOPIC, YAW_TOPIC

CLOCK_JUMP_S = 1.0  # node clock jumps at least this big (either way) are counted
LOG_THROTTLE_S = 5.0  # repeated per-frame warnings: at most one per this many seconds
LEVELS = {'ok': DiagnosticStatus.OK, 'warn': DiagnosticStatus.WARN}
YawStamped = message_class(YAW_STAMPED)  # the one type constant: replay reads the same


# detection_type -> (topic, candidates of one message), from the registry (detection_types).
# A RegionOfInterest has no header and no class: its candidates need the target class id.
INPUTS = {name: (t.topic, t.candidates) for name, t in REGISTRY.items()}


class YawWiring:
    """
    Messages in and out of the live pipeline: what the plain and the lifecycle node share.

    declare (parameters) -> configure (model, pipeline, publishers, service,
    diagnostics) -> activate (subscriptions, target-loss timer) and back.
    """

    pipeline = None  # until configured
    _sub = None      # until activated

    def _declare(self):
        try:
            for name, setting in SETTINGS.items():
                self.declare_parameter(name, setting.default, descriptor(setting))
        except Exception as exc:  # bad override type or range: rclpy's own exception types
            raise StartupError(f'parameter: {exc}') from None
        self._pending_model = None
        self._guard = guard = CallbackGuard(lambda text: self.get_logger().error(text))
        self.add_on_set_parameters_callback(guard(
            self._validate_parameters,
            lambda exc, _: SetParametersResult(successful=False, reason=f'refused: {exc!r}')))
        self.add_post_set_parameters_callback(guard(self._apply_parameters))

    def _publisher(self, msg_type, topic):
        return self.create_publisher(msg_type, topic, OUTPUT_DEPTH)

    def _configure(self):
        settings = {name: self.get_parameter(name).value for name in SETTINGS}
        for name, value in settings.items():
            problem = check_setting(name, value)
            if problem:
                raise StartupError(f"parameter '{name}': {problem}")
        model = load_node_model(settings['model_path'])
        self._input_topic, self._candidates = INPUTS[settings['detection_type']]
        self._input_type = DETECTION_MSGTYPES[settings['detection_type']]
        package, class_name = package_and_name(self._input_type)
        try:
            self._input_class = getattr(importlib.import_module(f'{package}.msg'), class_name)
        except ImportError as exc:
            raise StartupError(f"detection_type {settings['detection_type']} needs the "
                               f'{package} package ({exc}): {HOW_TO_GET[package]}; '
                               'or set detection_type:=roi') from None
        clock = self.get_clock()
        # The target timeout runs on the steady clock, or on the node's (target_timeout_clock).
        self._node_timeout = settings['target_timeout_clock'] == 'node'
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.pipeline = LivePipeline(model, settings, now_ns=lambda: clock.now().nanoseconds,
                                     monotonic=(lambda: clock.now().nanoseconds * 1e-9)
                                     if self._node_timeout else time.monotonic)
        self._warned = set()   # of WAITING_FOR_CAMERA's reasons, and of other classes seen
        self._other_types = set()  # other message types seen on the input topic (warned once)
        self._pub = self._publisher(Float64, YAW_TOPIC)
        self._std_pub = self._publisher(Float64, YAW_STD_TOPIC)
        self._stamped_pub = (self._publisher(YawStamped, YAW_STAMPED_TOPIC)
                             if settings['publish_stamped'] else None)
        # The outputs go out as their serialized bytes (building messages per frame cost
        # as much as the rest of the callback): outputs.NodeOutputs.
        self._out = NodeOutputs(self._pub, self._std_pub, self._stamped_pub)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        guard = self._guard
        self._srv = self.create_service(Trigger, '~/reload_model',
                                        guard(self._on_reload, self._reload_crashed))
        self._diag_timer = self.create_timer(1.0, guard(self._publish_diagnostics),
                                             clock=self._steady)
        self._jump_handle = clock.create_jump_callback(
            JumpThreshold(min_forward=Duration(seconds=CLOCK_JUMP_S),
                          min_backward=Duration(seconds=-CLOCK_JUMP_S)),
            post_callback=guard(self._on_clock_jump))
        model = self.pipeline.model
        self.get_logger().info(
            f'{model.kind} model {model.path}; publishing '
            f'{self.resolve_topic_name(YAW_TOPIC)} in {self._convention()}')

    def _activate(self):
        settings = self.pipeline.settings
        qos = qos_profile_sensor_data
        if settings['input_qos'] == 'reliable':
            qos = QoSProfile(depth=RELIABLE_INPUT_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        guard = self._guard
        events = SubscriptionEventCallbacks(matched=guard(self._on_publishers_changed))
        callback = self._on_roi if self._candidates is None else self._on_detections
        self._sub = self.create_subscription(self._input_class, self._input_topic,
                                             guard(callback), qos, event_callbacks=events)
        self._info_sub = self.create_subscription(CameraInfo, CAMERA_INFO_TOPIC,
                                                  guard(self._on_camera_info), qos)
        self._lost_timer = self.create_timer(0.05, guard(self._check_lost),
                                             clock=self.get_clock() if self._node_timeout
                                             else self._steady)

    def _deactivate(self):
        if self._sub is not None:
            for entity in (self._sub, self._info_sub):
                self.destroy_subscription(entity)
            self.destroy_timer(self._lost_timer)
            self._sub = None

    def _cleanup(self):
        self._deactivate()
        if self.pipeline is not None:
            for pub in (self._pub, self._std_pub, self._stamped_pub, self._diag_pub):
                if pub is not None:
                    self.destroy_publisher(pub)
            self.destroy_service(self._srv)
            self.destroy_timer(self._diag_timer)
            self._jump_handle.unregister()
            self.pipeline = None

    def _convention(self):
        s = self.pipeline.settings
        return convention_text(s['output_units'], s['output_sign'])

    # -- parameters and model: validate in on-set, apply in post-set
    def _validate_parameters(self, params):
        self._pending_model = None
        for p in params:
            if p.name not in SETTINGS:
                continue
            problem = check_setting(p.name, p.value)
            if self.pipeline is None:  # not configured yet: configure reads every setting
                if problem:
                    return SetParametersResult(successful=False, reason=f'{p.name}: {problem}')
                continue
            current = self.pipeline.settings[p.name]
            if not problem and SETTINGS[p.name].startup_only and p.value != current:
                problem = f'set at startup only (it is {current!r}); restart the node to change it'
            if problem:
                return SetParametersResult(successful=False, reason=f'{p.name}: {problem}')
            if p.name == 'model_path' and p.value != current:
                try:
                    self._pending_model = load_node_model(p.value)
                except StartupError as exc:  # refused: parameter and model stay as they are
                    self.get_logger().error(f'model_path refused, keeping '
                                            f'{self.pipeline.model.path}: {exc}')
                    return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params):
        if self.pipeline is None:
            return
        settings = dict(self.pipeline.settings)
        settings.update((p.name, p.value) for p in params if p.name in SETTINGS)
        if self._pending_model is not None:
            self._use_model(self._pending_model)
            self._pending_model = None
        self.pipeline.apply(settings)

    def _use_model(self, model):
        self.pipeline.use_model(model)
        self.get_logger().info(f'loaded {model.kind} model {model.path}')

    def _reload_failed(self, reason):
        self.pipeline.reload_failed(reason)
        self.get_logger().error(
            f'model reload failed, keeping {self.pipeline.model.path}: {reason}')

    def _on_reload(self, request, response):
        try:
            model = load_node_model(self.pipeline.settings['model_path'])
        except StartupError as exc:
            self._reload_failed(str(exc))
            response.success = False
            response.message = f'reload failed, keeping {self.pipeline.model.path}: {exc}'
            return response
        self._use_model(model)
        response.success = True
        response.message = f'loaded {model.kind} model {model.path}'
        return response

    def _reload_crashed(self, exc, request, response):
        response.success = False
        response.message = f'reload failed: {exc!r}'
        return response

    # -- inputs
    def _on_camera_info(self, msg):
        old = self.pipeline.camera_info(msg.width, msg.height, msg.k, msg.d,
                                        msg.distortion_model, msg.header.frame_id)
        if old is not None:
            w, h = self.pipeline.info_size
            self.get_logger().info(f'image size changed {old[0]}x{old[1]} -> {w}x{h}; '
                                   f'it applies from the next detection')
        notice = self.pipeline.take_notice()
        if notice:
            self.get_logger().warning(notice)

    def _on_publishers_changed(self, status):
        if status.current_count_change < 0 and status.current_count == 0:
            self.get_logger().info(  # publishers come and go (a restart, a bag's end)
                'no detection publisher left; the target will count as lost after '
                f'{self.pipeline.settings["target_timeout"]} s')
        elif status.current_count_change > 0:
            self.get_logger().info(f'detection publishers: {status.current_count}')

    def _on_clock_jump(self, jump):
        self.pipeline.counters.clock_jumps += 1
        self.get_logger().warning(f'node clock jumped by {jump.delta.nanoseconds * 1e-9:+.3f} s'
                                  + (' (target_timeout_clock node: the timeout follows it)'
                                     if self._node_timeout else
                                     ' (target timeout unaffected: it uses the steady clock)'))

    def _on_detections(self, msg):
        t0 = time.perf_counter()
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        self._process(self._candidates(msg), stamp_ns, msg.header, t0)

    def _on_roi(self, msg):
        t0 = time.perf_counter()
        target = self.pipeline.settings['target_class_id'].partition(',')[0].strip()
        self._process(candidates_from_roi(msg.x_offset, msg.y_offset, msg.width, msg.height,
                                          target), 0, None, t0)

    def _publish(self, value, header):
        self._out.yaw(value)
        if self._out.stamped_wanted():
            s = self.pipeline.settings
            if header is not None:
                sec, nanosec = header.stamp.sec, header.stamp.nanosec
            else:
                sec, nanosec = divmod(self.get_clock().now().nanoseconds, 1_000_000_000)
            yaw = math.radians(value) if s['output_units'] == 'deg' else value
            self._out.stamped(-yaw if s['output_sign'] == 'positive_right' else yaw, sec,
                              nanosec, s['stamped_frame_id'])

    def _process(self, candidates, stamp_ns, header, t0):
        value, reason, stamp_jump, _ = self.pipeline.frame(candidates, stamp_ns)
        if value is not None:
            self._publish(value, header)
            std = self.pipeline.last_std
            if reason is None and std is not None:   # a model file with an interval
                self._out.std(std)
            if reason is None:
                self.pipeline.counters.latency.append(time.perf_counter() - t0)
        if stamp_jump:
            self.get_logger().warning(
                'detection stamps jumped back more than '
                f'{self.pipeline.settings["clock_jump_threshold"]} s: taken as a clock jump of '
                'the source; filters restart', throttle_duration_sec=LOG_THROTTLE_S)
        if reason == WRONG_CLASS:
            self._warn_classes(candidates)
        elif reason in WAITING_FOR_CAMERA and reason not in self._warned:
            self._warned.add(reason)    # said once; a camera model needs K, not only a size
            text = WAITING_FOR_CAMERA[NO_INTRINSICS if self.pipeline.camera_mode else reason]
            self.get_logger().warning(text.format(topic=self.resolve_topic_name(
                CAMERA_INFO_TOPIC)))

    def _warn_classes(self, candidates):
        """Say once per class that detections of it are not the target (no output for them)."""
        for c in candidates:
            if c[0] not in self._warned:
                self._warned.add(c[0])
                self.get_logger().warning(wrong_class_text(
                    c[0], self.pipeline.settings['target_class_id']))

    def _check_lost(self):
        lost = self.pipeline.check_lost()
        if lost is None:
            return
        age, value = lost
        self.get_logger().info(f'target lost (no accepted detection for {age:.2f} s)')
        if value is not None:
            self._publish(value, None)

    # -- diagnostics
    def _check_input_types(self):
        """Warn once per type when a publisher on our input topic sends another type."""
        if self._sub is None:
            return
        topic = self._sub.topic_name
        for info in self.get_publishers_info_by_topic(topic):
            found = info.topic_type
            if found != self._input_type and found not in self._other_types:
                self._other_types.add(found)
                self.get_logger().warning(other_type_text(
                    topic, found, self._input_type, self.pipeline.settings['detection_type']))

    def diagnostics_status(self):
        """Return the node's DiagnosticStatus (also what tests inspect)."""
        publishers = self._sub.get_publisher_count() if self._sub is not None else 0
        level, summary, values = self.pipeline.status(publishers)
        values['input_type'] = self._input_type
        values['other_input_types'] = ','.join(sorted(self._other_types))
        values.update(self._guard.values())
        if self._guard.failures and level == 'ok':
            level, summary = 'warn', 'callbacks failed (callback_error_causes)'
        if self._sub is None:
            level, summary = 'ok', 'inactive (lifecycle)'
        fqn = self.get_fully_qualified_name()  # two UAVs' nodes must not share a status name
        return DiagnosticStatus(level=LEVELS[level], name=f'{fqn}: fuzzy yaw',
                                message=summary, hardware_id=fqn,
                                values=[KeyValue(key=k, value=v) for k, v in values.items()])

    def _publish_diagnostics(self):
        self._check_input_types()
        msg = DiagnosticArray(status=[self.diagnostics_status()])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(msg)


class YawNode(MountWiring, PredictionWiring, YawWiring, Node):
    """The live node. Construct with rclpy kwargs (context, parameter_overrides, ...)."""

    def __init__(self, node_name='yaw_node', **kwargs):
        super().__init__(node_name, **kwargs)
        try:
            self._declare()
            self._configure()
            self._activate()
        except BaseException:
            self.destroy_node()
            raise


def main(args: Any = None, release_signals: Any = None) -> Any:
    """Run yaw_node until Ctrl-C; 1 with a one-line error if it cannot start."""
    return spin(YawNode, 'yaw_node', args, release_signals)


if __name__ == '__main__':
    sys.exit(main())
