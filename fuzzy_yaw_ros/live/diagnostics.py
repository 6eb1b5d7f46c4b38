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

"""What the pipeline counts, and the node's diagnostics made of it."""

import collections
import json
import math
from typing import Any

from .output import convention_text
from ..data.cameras import describe_size, model_cameras

LATENCY_WINDOW = 1000


# A frame whose 90 % interval is wider than this (degrees, full width) counts as wide
# (wide_interval_fraction).
WIDE_INTERVAL_DEG = 2.0


class Counters:
    """What the pipeline counted since it started (the node's diagnostics)."""

    def __init__(self, monotonic):
        self.messages_in = 0
        self.period_in = 0
        self.period_start = monotonic()
        self.accepted = 0
        self.published = 0
        self.out_of_range = 0
        self.wide_interval = 0      # accepted frames with a 90 % interval over WIDE_INTERVAL_DEG
        self.lost_events = 0
        self.camera_info_in = 0
        self.camera_info_rejected = 0
        self.camera_mismatch = 0    # CameraInfo messages of a camera a paper model was not fit on
        self.image_size_changes = 0
        self.stamp_jumps = 0
        self.clock_jumps = 0
        self.rejected = collections.Counter()
        self.clipped = 0            # boxes partly outside the image, clipped to it
        self.no_output = collections.Counter()
        self.latency = collections.deque(maxlen=LATENCY_WINDOW)


def pipeline_status(pipeline: Any, detection_publishers: int) -> tuple[str, str, dict[str, str]]:
    """Return (level 'ok' | 'warn', summary, {key: text}): the node's diagnostics."""
    c = pipeline.counters
    now = pipeline.monotonic()
    rate = c.period_in / max(1e-9, now - c.period_start)
    c.period_in, c.period_start = 0, now
    lat = sorted(c.latency)
    size = pipeline.image_size()
    level, summary = _level_summary(pipeline, size)
    s = pipeline.settings
    pitch, pitch_source = pipeline.pitch_in_force()
    values = {
        'model_kind': pipeline.model.kind,
        'feature_set': 'camera' if pipeline.camera_mode else 'paper',
        'model_cameras': '; '.join(m.describe() for m in model_cameras(pipeline.model)) or 'none',
        'camera': (pipeline.camera.describe() if pipeline.camera is not None else
                   describe_size(pipeline.info_size) + ' (no calibrated K)'),
        'camera_pitch_deg': f'{pitch:g} ({pitch_source})',
        'camera_mount': f"{s['camera_mount']}; {pipeline.mounts.describe()}",
        'tf_static_in': str(pipeline.mounts.messages),
        'tf_static_rejected': str(pipeline.mounts.rejected),
        'attitude': pipeline.attitude.describe(),
        'attitude_in': str(pipeline.attitude.received),
        'attitude_rejected': str(pipeline.attitude.rejected),
        'attitude_used': str(pipeline.attitude.used),
        'attitude_stale': str(pipeline.attitude.stale),
        'camera_mismatch': str(c.camera_mismatch),
        'model_path': str(pipeline.model.path),
        'model_provenance': json.dumps(pipeline.model.provenance, separators=(',', ':'),
                                       sort_keys=True, default=str),
        'output_convention': convention_text(s['output_units'], s['output_sign']),
        'detection_type': s['detection_type'],
        'image_size': '%dx%d' % size if size else 'unknown',
        'input_rate_hz': f'{rate:.2f}',
        'messages_in': str(c.messages_in),
        'accepted': str(c.accepted),
        'published': str(c.published),
        'out_of_training_range': str(c.out_of_range),
        'out_of_training_range_fraction':
            f'{c.out_of_range / c.accepted:.4f}' if c.accepted else '0',
        # What is normal: the training set's own share outside the same box.
        'out_of_training_range_fraction_train': _fraction_text(
            pipeline.model.train_out_of_range_fraction_),
        **_interval_values(pipeline, c),
        'latency_p50_us': f'{_percentile(lat, 0.5) * 1e6:.1f}',
        'latency_p99_us': f'{_percentile(lat, 0.99) * 1e6:.1f}',
        'latency_max_us': f'{(lat[-1] if lat else float("nan")) * 1e6:.1f}',
        'target_lost': str(pipeline.lost).lower(),
        'target_lost_events': str(c.lost_events),
        'last_reload_error': pipeline.last_reload_error,
        'camera_info_in': str(c.camera_info_in),
        'camera_info_rejected': str(c.camera_info_rejected),
        'image_size_changes': str(c.image_size_changes),
        'stamp_jumps': str(c.stamp_jumps),
        'clock_jumps': str(c.clock_jumps),
        'detection_publishers': str(detection_publishers),
    }
    values.update(pipeline.predictor.status(pipeline.now_ns()) if pipeline.predictor is not None
                  else {'prediction': 'off'})
    for reason, n in sorted(c.rejected.items()):
        values[f'rejected_box.{reason}'] = str(n)
    values['clipped_boxes'] = str(c.clipped)
    for reason, n in sorted(c.no_output.items()):
        values[f'no_output.{reason}'] = str(n)
    return level, summary, values


def _interval_values(pipeline, c):
    """Return the interval entries: the last yaw's std and the share of wide frames."""
    if pipeline._interval is None:
        return {'yaw_std': 'unknown (the model file has no interval)'}
    return {'yaw_std': 'none yet' if pipeline.last_std is None else f'{pipeline.last_std:.6g}',
            'wide_interval_frames': str(c.wide_interval),
            'wide_interval_fraction': f'{c.wide_interval / c.accepted:.4f}' if c.accepted
            else '0',
            'wide_interval_threshold_deg': f'{WIDE_INTERVAL_DEG:g} (full 90% width)'}


def _level_summary(pipeline, size):
    """Return the diagnostics' level and one-line summary: what is worst now."""
    level, summary = 'ok', 'tracking target'
    if size is None:
        level, summary = 'warn', 'waiting for the image size'
    elif pipeline.camera_mode and pipeline.camera is None:
        level, summary = 'warn', (pipeline.camera_problem or 'waiting for a calibrated '
                                  'CameraInfo (K) for the camera model')
    elif pipeline.lost:
        level, summary = 'warn', 'target lost'
    if pipeline.mismatch:
        level, summary = 'warn', pipeline.mismatch
    if pipeline.last_reload_error:
        level, summary = 'warn', 'model reload failed (old model in service)'
    return level, summary


def _fraction_text(fraction):
    """Return a diagnostics fraction with four decimals, or 'unknown'."""
    return 'unknown' if fraction is None else f'{fraction:.4f}'


def _percentile(sorted_values, q):
    if not sorted_values:
        return float('nan')
    k = min(len(sorted_values) - 1, max(0, int(math.ceil(q * len(sorted_values))) - 1))
    return sorted_values[k]
