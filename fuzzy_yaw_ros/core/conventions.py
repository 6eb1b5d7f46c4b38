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
The label conventions a model can be fitted in (docs/conventions.md, angles and signs).

`relative` (model space): positive = target to the RIGHT; `paper`: the paper's world-frame
atan2(dy, dx), positive LEFT. Whatever turns a prediction into a sign asks here.
"""

RELATIVE = 'relative'
PAPER = 'paper'
LABEL_MODES = (RELATIVE, PAPER)

# What a model file says about its labels, per convention (the relative one is
# what every model file has said since version 1).
FILE_CONVENTION = {
    RELATIVE: {
        'quantity': 'bearing of the UGV from the camera forward axis, horizontal plane',
        'units': 'deg',
        'positive': 'right (clockwise seen from above)',
    },
    PAPER: {
        'quantity': 'world-frame bearing of the UGV from the UAV, atan2(dy, dx), horizontal '
                    "plane (the paper's label mode)",
        'units': 'deg',
        'positive': 'left (counter-clockwise seen from above, z-up world)',
    },
}

# A few words for people (recording provenance), and the same as a header line
# of evaluate, explain and the CLI's help.
TEXT = {
    RELATIVE: 'degrees, positive = target to the right of the camera axis',
    PAPER: "degrees, positive = LEFT (the paper's world-frame atan2 bearing)",
}
SUMMARY = {mode: 'yaw in ' + text for mode, text in TEXT.items()}

# Multiply a prediction by this to get model space (degrees, positive right).
TO_RIGHT = {RELATIVE: 1.0, PAPER: -1.0}


def mode_of_file_convention(convention: dict) -> str | None:
    """Return the label mode whose FILE_CONVENTION equals `convention`, else None."""
    for mode, text in FILE_CONVENTION.items():
        if convention == text:
            return mode
    return None
