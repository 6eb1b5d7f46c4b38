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
The live pipeline the node, replay and fly share (no rclpy), one module per seam.

settings (the parameters), candidates (target choice), stamps, output (the convention),
diagnostics (the counters), pipeline (LivePipeline: one frame in, one yaw or a counted reason
out). Every part's public names are importable from here.
"""

from .candidates import ALL_BOXES_INVALID, decide_target, TargetDecision
from .diagnostics import Counters, LATENCY_WINDOW
from .mount import AttitudeState, MountState, roll_pitch_deg, TF_STATIC_TOPIC
from .output import convention_text, from_output, to_output
from .pipeline import (FrameResult, LivePipeline, NO_IMAGE_SIZE, NO_INTRINSICS,
                       NON_FINITE_OUTPUT, NOT_A_FRAME_NOW)
from .prediction import command_law, GYRO_SOURCES, PredictedOutput, Predictor
from .settings import (check_setting, DEFAULT_MODEL, default_model_path, default_settings,
                       DETECTION_MSGTYPES, DETECTION_TYPES, FLIGHT_NODE_SETTINGS, INPUT_QOS,
                       LOST_BEHAVIORS, MOUNT_CHOICES, PACKAGE, PAPER_MODEL, param_dirs,
                       RELIABLE_INPUT_DEPTH, Setting, SETTINGS, SIGNS, SMOOTHING, UNITS)
from .stamps import OUT_OF_ORDER, STAMP_JUMP, StampOrder, TOO_OLD
from ..core.selection import Candidate
from ..detection_types import (candidates_from_detections, candidates_from_roi,
                               candidates_from_yolo)

__all__ = [
    'ALL_BOXES_INVALID', 'AttitudeState', 'Candidate', 'candidates_from_detections',
    'candidates_from_roi', 'candidates_from_yolo', 'check_setting', 'command_law',
    'convention_text', 'Counters', 'decide_target', 'DEFAULT_MODEL', 'default_model_path',
    'default_settings', 'DETECTION_MSGTYPES', 'DETECTION_TYPES', 'FLIGHT_NODE_SETTINGS',
    'FrameResult', 'from_output', 'GYRO_SOURCES', 'INPUT_QOS', 'LATENCY_WINDOW',
    'LivePipeline', 'LOST_BEHAVIORS', 'MOUNT_CHOICES', 'MountState', 'NO_IMAGE_SIZE',
    'NO_INTRINSICS', 'NON_FINITE_OUTPUT', 'NOT_A_FRAME_NOW', 'OUT_OF_ORDER', 'PACKAGE',
    'PAPER_MODEL', 'param_dirs', 'PredictedOutput', 'Predictor', 'RELIABLE_INPUT_DEPTH',
    'roll_pitch_deg', 'Setting', 'SETTINGS', 'SIGNS', 'SMOOTHING', 'STAMP_JUMP', 'StampOrder',
    'TargetDecision', 'TF_STATIC_TOPIC', 'to_output', 'TOO_OLD', 'UNITS',
]
