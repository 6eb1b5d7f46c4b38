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

"""What yaw_node.py uses besides its wiring: descriptors, model loader, guard, spin loop."""

import collections
import functools
from pathlib import Path
import signal
import sys
import traceback
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
import rclpy
from rclpy.executors import ExternalShutdownException

from .executors import make_executor
from ..core import load_model
from ..errors import FuzzyYawError, StartupError
from ..live import default_model_path, DETECTION_MSGTYPES, NO_IMAGE_SIZE, NO_INTRINSICS

# What the node says once when frames wait for the camera topic.
WAITING_FOR_CAMERA = {
    NO_IMAGE_SIZE: 'no image size yet: waiting for {topic} or parameters '
                   'image_width/image_height; publishing nothing until then',
    NO_INTRINSICS: 'the camera-feature model needs a calibrated {topic} (K, D): none yet, '
                   'publishing nothing until then (no_output.no_intrinsics); without a '
                   'calibration, set model_path to the shipped sugeno.json (image size only)',
}


def other_type_text(topic: Any, found: Any, input_type: Any, detection_type: Any) -> Any:
    """Say that a publisher on the input topic sends a type the node does not take."""
    hint = [t for t, msgtype in DETECTION_MSGTYPES.items() if msgtype == found]
    return (f'{topic} has a publisher of {found}, but this node takes {input_type} '
            f'(detection_type {detection_type}): its messages never arrive'
            + (f'; set detection_type:={hint[0]}' if hint else ''))


def wrong_class_text(class_id: Any, target_class_id: Any) -> str:
    """Say that detections of `class_id` give no output (said once per class)."""
    return (f'detections of class {class_id!r} are not the target (target_class_id '
            f'{target_class_id!r}) and give no output (no_output.wrong_class); to follow them, '
            f"add it: target_class_id:='{target_class_id},{class_id}'")


def descriptor(setting: Any) -> ParameterDescriptor:
    """Describe one live.SETTINGS entry for rclpy (choices go into the text)."""
    description = setting.description
    if setting.choices:
        description += ' (one of: ' + ', '.join(setting.choices) + ')'
    if setting.startup_only:
        description += '; set at startup only (read-only)'
    d = ParameterDescriptor(description=description, read_only=setting.startup_only)
    if setting.float_range:
        lo, hi = setting.float_range
        d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi),
                                                     step=0.0)]
    if setting.int_range:
        lo, hi = setting.int_range
        d.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=1)]
    return d


def load_node_model(path: str) -> Any:
    """Load the model file `path` ('' = the shipped one), or raise StartupError."""
    try:
        return load_model(Path(path) if path else default_model_path())
    except FuzzyYawError as exc:
        raise StartupError(str(exc)) from None


def cause_of(name: Any, exc: Any) -> str:
    """Return where an exception came from, without its message: 'name: Type at file.py:12'."""
    frames = traceback.extract_tb(exc.__traceback__)
    where = f' at {Path(frames[-1].filename).name}:{frames[-1].lineno}' if frames else ''
    return f'{name}: {type(exc).__name__}{where}'


class CallbackGuard:
    """
    Wrap the node's callbacks: an exception is counted and logged once per cause.

    The node lives on: a message, timer tick or request that fails is counted
    (diagnostics callback_errors) instead of ending the executor's spin. The
    cause is the callback, the exception type and where it was raised: the
    same fault on every message is one log line, a new one is another.
    """

    def __init__(self, log):
        self.log = log   # log(text): the node logger's error
        self.causes = collections.Counter()

    @property
    def failures(self) -> int:
        """How many callback runs failed, every cause together."""
        return sum(self.causes.values())

    def failed(self, name: Any, exc: Any) -> None:
        """Count one failure of callback `name`; log it if its cause is new."""
        cause = cause_of(name, exc)
        self.causes[cause] += 1
        if self.causes[cause] == 1:
            self.log(f'callback {cause} failed: {exc} (the node goes on; this cause is '
                     'counted in diagnostics callback_errors and not logged again)')

    def __call__(self, callback, fallback=None):
        """Return `callback` guarded; `fallback(exc, *args)` makes its return on failure."""
        name = callback.__name__.lstrip('_')

        @functools.wraps(callback)
        def guarded(*args):
            try:
                return callback(*args)
            except Exception as exc:  # any fault of a callback is counted here
                self.failed(name, exc)
                return fallback(exc, *args) if fallback is not None else None
        return guarded

    def values(self) -> dict[str, str]:
        """Diagnostics entries: the total and the failures of each cause."""
        return {'callback_errors': str(self.failures),
                'callback_error_causes': '; '.join(f'{cause} x{n}' for cause, n
                                                   in sorted(self.causes.items()))}


def spin(make_node: Any, who: Any, args: Any = None, release_signals: Any = None) -> Any:
    """
    Run the node `make_node()` makes until Ctrl-C; 1 with a one-line error if it cannot start.

    release_signals: the signal mask to restore once the node and its executor
    exist (the executables hold SIGINT/SIGTERM while they import and start, see
    entry.py: rclpy's handler shutting the context down under a half-made
    executor would end in a traceback).
    """
    rclpy.init(args=args)
    node = None
    try:
        node = make_node()
        executor = make_executor(node)  # the node's `executor` parameter (ros/executors.py)
        executor.add_node(node)
        if release_signals is not None:  # a signal held meanwhile is delivered here
            signal.pthread_sigmask(signal.SIG_SETMASK, release_signals)
        executor.spin()
    except StartupError as exc:
        print(f'{who}: error: {exc}', file=sys.stderr)
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
