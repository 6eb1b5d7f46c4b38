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
What the fuzz tests of the input surfaces (test_fuzz_*.py) share.

Hypothesis settings and byte strategies, outcome notes, and two small fitted
models whose predictions must stay finite for every accepted input.
"""

import math

from fuzzy_yaw_ros.core import box_features, MamdaniYaw, model_inputs, SugenoYaw
import numpy as np
from optional import need
from synthetic import synthetic_boxes

hypothesis = need('hypothesis')
st = hypothesis.strategies

BOXES, YAW = synthetic_boxes(400, seed=6)
_X = model_inputs(box_features(BOXES, 640, 480))
MODELS = (SugenoYaw().fit(_X, YAW), MamdaniYaw().fit(_X, YAW))
# The file-based tests share module-scoped fixtures and rewrite their files in
# one scratch directory per example, so the function-scoped check does not apply.
FIXTURES_OK = {'deadline': None,
               'suppress_health_check': [hypothesis.HealthCheck.function_scoped_fixture]}


class Quiet(dict):
    """A fixture value that failure reports show by its keys (the values are long)."""

    def __repr__(self):
        return '<' + ', '.join(self) + '>'


def note(outcome):
    """Count an outcome in the --hypothesis-show-statistics report (inside @given only)."""
    if hypothesis.control.currently_in_test_context():
        hypothesis.event(outcome)


def offsets(n):
    """Positions in n bytes, spread over all of them (integers alone favour small ones)."""
    return st.one_of(st.integers(0, n - 1),
                     st.floats(0, 1, exclude_max=True).map(lambda f: int(f * n)))


@st.composite
def byte_mutation(draw, data):
    """Bytes of a file cut at a random offset, or with random bytes overwritten."""
    if draw(st.booleans(), label='truncate'):
        return data[:draw(offsets(len(data)), label='cut at')]
    out = bytearray(data)
    for _ in range(draw(st.integers(1, 8), label='changes')):
        at = draw(offsets(len(out)), label='at')
        out[at:at + 1] = draw(st.binary(min_size=0, max_size=3), label='bytes')
    return bytes(out)


def predict_finite(features):
    """Both models give finite yaws, vectorized and one by one, for (N, 4) feature rows."""
    x = model_inputs(np.asarray(features, dtype=float).reshape(-1, 4))
    for model in MODELS:
        assert np.isfinite(model.predict(x)).all()
        for row in x:
            assert math.isfinite(model.predict_one(*map(float, row)))
