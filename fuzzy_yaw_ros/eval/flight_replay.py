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
Open loop on a recorded flight: `replay --prediction`'s answers scored at their publish time.

`predicting_flight` flies a model with prediction in process (the flight to record);
`write_flight_bag` records it (its gyro on /imu); `replay --prediction --yaws CSV` runs it
through the node over DDS on the recording's clock; `replay_publish_errors` scores each
answer of that CSV against the flight's true bearing at its publish stamp, as fly scores
its in-process answers (publish_error_deg, publish_error_fast_deg, fast_turn_answers).
"""

import csv
from dataclasses import fields, replace
import math
from typing import Any

import numpy as np

from .flight import flight_metrics, fly, truth_at
from .flight_node import controllers_from, in_process_node
from .flight_scene import FlightConfig, make_scenario, scene_defaults
from ..errors import DataFileError

# The realism options off: the plain scene.
PLAIN: dict[str, Any] = {'standoff_m': 0.0, 'tilt': 0.0, 'box_bias_px': 0.0,
                         'competing_fp_rate': 0.0, 'occlusion_rate_hz': 0.0}


def scenario(seed: int, seconds: float, name: str = 'crossing', gain: float = 24.0,
             realism: bool = False, **flight: Any) -> Any:
    """Return fly's scene for one seed, realism on or off (`flight`: FlightConfig fields)."""
    from ..data.simulator import SimConfig
    base = scene_defaults()
    sim = SimConfig(**dict({f.name: getattr(base, f.name) for f in fields(base)},
                           seconds=float(seconds), seed=int(seed)))
    return make_scenario(sim, FlightConfig(scenario=name, gain=float(gain),
                                           **({} if realism else PLAIN), **flight))


def predicting_flight(scn: Any, model_path: str, **settings: Any) -> Any:
    """
    Fly `model_path` through the node's pipeline with prediction on (the gyro on imu).

    settings: other node settings (e.g. prediction_association='gated').
    """
    from ..core import load_model
    from ..live import default_settings
    (c,) = controllers_from([model_path], [])
    return fly(scn, in_process_node(c, load_model(model_path), scn,
                                    default_settings(**{'prediction': True, **settings})))


def replay_answers(scn: Any, yaws_csv: str) -> np.ndarray:
    """
    (N, 3) the answers of `replay --prediction --yaws`: publish time (s), frame, value.

    Each CSV row a frame the node answered, matched to its frame of the scenario by its
    detection stamp; value is yaw_live_deg (model degrees, + = right), times from the start.
    """
    start = scn.sim.start_epoch
    frame_stamp = scn.frame_t + scn.sim.camera_clock_offset_ms / 1e3
    rows = []
    with open(yaws_csv, newline='') as handle:
        for n, row in enumerate(csv.DictReader(handle), start=2):
            if not row.get('yaw_live_deg') or not row.get('publish_stamp'):
                continue     # no answer (counted by replay itself)
            try:
                stamp, value, t_pub = (float(row[c]) for c in
                                       ('stamp', 'yaw_live_deg', 'publish_stamp'))
            except (KeyError, ValueError):
                raise DataFileError(f'{yaws_csv}: row {n}: stamp, yaw_live_deg and '
                                    'publish_stamp must be numbers') from None
            k = int(np.argmin(np.abs(frame_stamp - (stamp - start))))
            if not math.isclose(frame_stamp[k], stamp - start, abs_tol=1e-6):
                raise DataFileError(f'{yaws_csv}: row {n}: stamp {stamp!r} is no frame '
                                    'of the flight')
            rows.append((t_pub - start, k, value))
    return np.array(rows, dtype=float).reshape(-1, 3)


def replay_publish_errors(scn: Any, flight: Any, yaws_csv: str) -> dict[str, Any]:
    """
    Score the answers of `replay --prediction --yaws` at their publish stamps.

    Each answer (replay_answers) is compared with the flight's true bearing at its publish
    time, and the UAV's yaw rate then decides whether it was a fast turn.
    """
    rows = replay_answers(scn, yaws_csv)
    published = np.full((len(rows), 5), np.nan)
    if len(rows):
        published[:, :3] = rows
        published[:, 3], published[:, 4] = truth_at(scn, flight.uav_pos, flight.uav_ypr,
                                                    flight.yaw_rate, published[:, 0])
    m = flight_metrics(replace(flight, publish=published))
    return {key: m[key] for key in ('publish_error_deg', 'publish_error_fast_deg',
                                    'fast_turn_answers')} | {'answers': len(rows)}
