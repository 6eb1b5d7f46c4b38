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

"""bench/flight_ibvs.py: the frame classes, and an open loop that is the node's own answers."""

from types import SimpleNamespace

from bench_scripts import load_bench
import numpy as np


def test_frame_classes_partition_the_frames_and_mark_a_gaps_aftermath():
    bench = load_bench('flight_ibvs')
    t = np.arange(90) / 30.0
    answered = np.ones(90, dtype=bool)
    answered[10:15] = False           # 5 frames: a gap
    answered[60:64] = False           # 4 frames: not one
    in_view = np.ones(90, dtype=bool)
    in_view[12] = False
    masks = bench.frame_classes(answered, in_view, t)
    stacked = np.array([masks[c] for c in bench.CLASSES], dtype=int)
    assert (stacked.sum(axis=0) == 1).all()
    after = masks['answered, <= 1 s after a gap']
    assert np.flatnonzero(after).tolist() == list(range(15, 45))    # t[15] = 0.5 s, + 1 s
    assert np.flatnonzero(masks['in view, no answer']).tolist() == [10, 11, 13, 14, 60, 61,
                                                                    62, 63]
    assert np.flatnonzero(masks['out of view']).tolist() == [12]
    steady = masks['answered, steady']
    assert steady[:10].all() and steady[45:60].all() and steady[64:].all()


def test_open_loop_gives_the_answers_the_node_published():
    bench = load_bench('flight_ibvs')
    plan = bench.make_plan(SimpleNamespace(seconds=6.0, gain=8.0, fly_args=''))
    flights = bench.fly_seed(plan, 0, [(bench.MODEL, 8.0), ('ibvs', 8.0)])
    for (name, _), f in flights.items():
        ok = f['answered']
        assert ok.sum() > 50
        column = f['ol_model'] if name == bench.MODEL else f['ol_ibvs']
        np.testing.assert_allclose(column[ok], f['est'][ok], rtol=0, atol=1e-9)
        assert np.isfinite(f['c_x'][ok]).all()
    # the image law under-reads the level bearing on the default 25-degree-pitched camera
    ol = bench.open_loop_bins(list(flights.values()))
    assert 0.75 < ol['ibvs_slope'] < 0.9 and 0.95 < ol['model_slope'] < 1.05
