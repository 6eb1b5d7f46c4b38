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
Synthetic data for the tests and benches, in one place.

synthetic_boxes: boxes of a target seen by a pinhole camera, with bearing labels;
synthetic_inputs: the same as model inputs; synthetic_samples: model inputs drawn
directly (the differential tests and the inference bench); synthetic_training_set:
boxes with a smooth yaw law (the ROS tests' models); write_csv: a samples CSV.
"""

from fuzzy_yaw_ros.core import box_features, model_inputs
import numpy as np


def synthetic_boxes(n, seed=0, width=640, height=480):
    """(boxes (n,4), yaw_deg (n,)): a cuboid-ish target at random bearings and ranges."""
    rng = np.random.default_rng(seed)
    f = 500.0
    bearing = rng.uniform(-28, 28, n)                  # deg, positive = right
    rng_m = rng.uniform(1.0, 6.0, n)
    u = width / 2 + f * np.tan(np.radians(bearing))
    w = f * rng.uniform(0.35, 0.5, n) / rng_m
    h = f * rng.uniform(0.2, 0.3, n) / rng_m
    v = height / 2 + f * 1.2 / rng_m * 0.3
    x1 = np.clip(u - w / 2, 0, width - 2)
    x2 = np.clip(u + w / 2, x1 + 1, width)
    y1 = np.clip(v - h / 2, 0, height - 2)
    y2 = np.clip(v + h / 2, y1 + 1, height)
    yaw = bearing + rng.normal(0, 0.1, n)
    return np.c_[x1, y1, x2, y2], yaw


def synthetic_inputs(n, seed=0, width=640, height=480):
    """(X (n, 3) model inputs, yaw_deg (n,)) of synthetic_boxes."""
    boxes, yaw = synthetic_boxes(n, seed, width, height)
    return model_inputs(box_features(boxes, width, height)), yaw


def synthetic_samples(n, seed=0):
    """
    Realistic-looking features and bearing labels (degrees, positive right).

    c_x uniform 0.05..0.95, area log-uniform 0.001..0.1, aspect ratio
    0.4..2.0; label = (c_x - 0.5) * FOV plus a small smooth dependence on
    area and aspect ratio (lens/box effects) plus 1 deg Gaussian noise.
    """
    rng = np.random.default_rng(seed)
    c_x = rng.uniform(0.05, 0.95, n)
    area = 10.0 ** rng.uniform(-3.0, -1.0, n)
    ar = rng.uniform(0.4, 2.0, n)
    y = ((c_x - 0.5) * 70.0 * (1.0 + 0.05 * (ar - 1.2))
         + 0.5 * np.log10(area) + 1.0 + rng.normal(0.0, 1.0, n))
    return np.column_stack([c_x, area, ar]), y


def synthetic_training_set(n=400, seed=7):
    """(X, yaw_deg): model inputs of boxes in a 640x480 image under a smooth yaw law."""
    rng = np.random.default_rng(seed)
    cx = rng.uniform(60, 580, n)
    cy = rng.uniform(120, 360, n)
    bw = rng.uniform(20, 120, n)
    bh = bw * rng.uniform(0.5, 1.5, n)
    boxes = np.column_stack([cx - bw / 2, cy - bh / 2, cx + bw / 2, cy + bh / 2])
    X = model_inputs(box_features(boxes, 640, 480))
    y = (X[:, 0] - 0.5) * 60.0 + 2.0 * (X[:, 2] - 1.0) + rng.normal(0, 0.5, n)
    return X, y


def write_csv(path, n=600, seed=0, width=640, height=480):
    boxes, yaw = synthetic_boxes(n, seed, width, height)
    with open(path, 'w') as f:
        f.write('stamp,x1,y1,x2,y2,image_width,image_height,yaw_deg\n')
        for i, (b, t) in enumerate(zip(boxes, yaw)):
            x1, y1, x2, y2 = (float(v) for v in b[:4])
            f.write(f'{i / 30:.6f},{x1!r},{y1!r},{x2!r},{y2!r},{width},{height},{float(t)!r}\n')
    return path
