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

"""`fuzzy-yaw fly`: cli/fly.py's command, registered with --live flying the real node."""

from typing import Any

from . import fly


def register(subparsers: Any) -> None:
    """Add `fuzzy-yaw fly`, its --live flown by ros.flight_live."""
    fly.register(subparsers, live_flyer=_fly_live)


def _fly_live(scn, controller, settings, progress, clock='sim'):
    """Fly one controller with the yaw_node process (rclpy is imported only here)."""
    from ..ros.flight_live import fly_live
    return fly_live(scn, controller, settings, progress, clock)
