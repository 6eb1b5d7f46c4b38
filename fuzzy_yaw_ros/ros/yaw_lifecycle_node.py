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
`yaw_lifecycle_node`: yaw_node as a managed (lifecycle) node.

configure loads the model and makes the publishers, activate subscribes, deactivate stops the
yaw, cleanup releases (docs/node.md). A failed configure logs its one-line reason and stays
unconfigured; `autostart` configures and activates at start.
"""

import sys
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

from .mount_io import MountWiring
from .prediction_io import PredictionWiring
from .yaw_node import spin, YawWiring
from ..errors import StartupError


class YawLifecycleNode(MountWiring, PredictionWiring, YawWiring, LifecycleNode):
    """The managed node. Construct with rclpy kwargs (context, parameter_overrides, ...)."""

    def __init__(self, node_name='yaw_node', **kwargs):
        super().__init__(node_name, **kwargs)
        try:
            self._declare()
            autostart = self.declare_parameter('autostart', False, ParameterDescriptor(
                description='configure and activate at start (as a lifecycle manager would)',
                read_only=True)).value
        except BaseException:
            self.destroy_node()
            raise
        if autostart and self.trigger_configure() == TransitionCallbackReturn.SUCCESS:
            self.trigger_activate()

    def _publisher(self, msg_type, topic):
        return self.create_lifecycle_publisher(msg_type, topic, 10)

    def on_configure(self, state: Any) -> Any:
        """Load the model and create the publishers; stay unconfigured if that fails."""
        try:
            self._configure()
        except StartupError as exc:
            self.get_logger().error(f'configure failed: {exc}')
            self._cleanup()
            return TransitionCallbackReturn.FAILURE
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: Any) -> Any:
        """Subscribe; the lifecycle publishers are activated by the base class."""
        self._activate()
        return super().on_activate(state)

    def on_deactivate(self, state: Any) -> Any:
        """Unsubscribe: no more output until the next activate."""
        self._deactivate()
        return super().on_deactivate(state)

    def on_cleanup(self, state: Any) -> Any:
        """Release the model, publishers, service and diagnostics."""
        self._cleanup()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: Any) -> Any:
        """Release everything on the way out."""
        self._cleanup()
        return TransitionCallbackReturn.SUCCESS


def main(args: Any = None, release_signals: Any = None) -> Any:
    """Run yaw_lifecycle_node until Ctrl-C (it starts unconfigured)."""
    return spin(YawLifecycleNode, 'yaw_lifecycle_node', args, release_signals)


if __name__ == '__main__':
    sys.exit(main())
