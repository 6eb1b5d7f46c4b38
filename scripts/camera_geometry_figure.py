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

"""Draw docs/img/fig_camera_geometry.png: the camera feature set's geometry (docs/camera.md)."""

import math
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

OUT = Path(__file__).resolve().parents[1] / 'docs' / 'img' / 'fig_camera_geometry.png'


def main():
    pitch = math.radians(25.0)
    fig, (side, top) = plt.subplots(1, 2, figsize=(10, 4.2))
    # Side view: level forward to the right, down is down.
    side.annotate('', xy=(4.0, 0), xytext=(0, 0),
                  arrowprops={'arrowstyle': '->', 'color': '0.4', 'ls': '--'})
    side.text(4.05, 0.05, 'level forward', color='0.3', fontsize=9)
    axis = (3.6 * math.cos(pitch), -3.6 * math.sin(pitch))
    side.annotate('', xy=axis, xytext=(0, 0), arrowprops={'arrowstyle': '->', 'color': 'C0'})
    side.text(axis[0] + 0.05, axis[1] - 0.1, 'optical axis z', color='C0', fontsize=9)
    y = -0.25   # a ray above the optical axis (normalised y < 0)
    fwd, down = math.cos(pitch) - y * math.sin(pitch), y * math.cos(pitch) + math.sin(pitch)
    s = 3.2 / math.hypot(fwd, down)
    side.annotate('', xy=(s * fwd, -s * down), xytext=(0, 0),
                  arrowprops={'arrowstyle': '->', 'color': 'C3'})
    side.text(s * fwd + 0.05, -s * down + 0.05, 'ray (x, y, 1)', color='C3', fontsize=9)
    side.add_patch(matplotlib.patches.Arc((0, 0), 1.6, 1.6, theta1=-25, theta2=0, color='C0'))
    side.text(0.85, -0.25, 'pitch θ (down)', color='C0', fontsize=9)
    side.plot([0], [0], 'ks')
    side.text(-0.2, 0.2, 'camera', fontsize=9)
    side.text(0.0, -2.3, 'forward = cos θ − y sin θ\ndown = y cos θ + sin θ', fontsize=10)
    side.set_title('side view: the pitch brings the ray to the level frame', fontsize=10)
    side.set_xlim(-0.5, 5.2)
    side.set_ylim(-2.6, 1.0)
    side.set_aspect('equal')
    side.axis('off')
    # Top view: level forward up, right to the right.
    top.annotate('', xy=(0, 3.6), xytext=(0, 0),
                 arrowprops={'arrowstyle': '->', 'color': '0.4', 'ls': '--'})
    top.text(0.05, 3.65, 'level forward', color='0.3', fontsize=9)
    top.annotate('', xy=(2.6, 0), xytext=(0, 0),
                 arrowprops={'arrowstyle': '->', 'color': '0.4', 'ls': '--'})
    top.text(2.65, -0.1, 'right (x)', color='0.3', fontsize=9)
    bearing = math.radians(28.0)
    tip = (3.2 * math.sin(bearing), 3.2 * math.cos(bearing))
    top.annotate('', xy=tip, xytext=(0, 0), arrowprops={'arrowstyle': '->', 'color': 'C3'})
    top.plot(*tip, 's', color='C2', ms=14, alpha=0.6)
    top.text(tip[0] + 0.15, tip[1], 'target', color='C2', fontsize=9)
    top.add_patch(matplotlib.patches.Arc((0, 0), 2.0, 2.0, theta1=90 - 28, theta2=90,
                                         color='C3'))
    top.text(0.25, 1.15, 'bearing', color='C3', fontsize=9)
    top.text(-1.6, -0.9, 'bearing = atan2(x, cos θ − y sin θ)\n(degrees, positive = right)',
             fontsize=10)
    top.set_title('top view: the pinhole bearing', fontsize=10)
    top.set_xlim(-1.8, 3.6)
    top.set_ylim(-1.3, 4.0)
    top.set_aspect('equal')
    top.axis('off')
    fig.tight_layout()
    fig.savefig(OUT, dpi=110)


if __name__ == '__main__':
    main()
