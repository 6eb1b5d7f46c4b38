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

"""bench/node_latency.py's interleaved pass pairs: the targets' measure."""

from bench_scripts import load_bench


def test_pairs_alternate_their_order_and_give_second_over_first():
    bench = load_bench('node_latency')
    calls = []

    def runner(name, cpu):
        values = iter(cpu)

        def run(cands, r):
            calls.append(name)
            c = next(values)
            return 2.0 * c, c       # (wall, CPU) per frame
        return run
    first = runner('a', [10.0, 10.0, 20.0, 10.0, 5.0])
    second = runner('b', [99.0, 15.0, 30.0, 40.0, 10.0])
    cpu, wall = bench.interleaved(first, second, [], 4)
    assert calls == ['a', 'b', 'a', 'b', 'b', 'a', 'a', 'b', 'b', 'a']    # warm, then ABBA
    assert cpu == [1.5, 1.5, 4.0, 2.0] and wall == cpu          # each pair's own passes


def test_prediction_pairs_measure_every_mode_with_prediction_on_and_off(capsys):
    bench = load_bench('node_latency')
    from fuzzy_yaw_ros.live import candidates_from_roi
    cands = [candidates_from_roi(100 + 7 * k, 200, 60, 45, 'ugv') for k in range(40)]
    out = bench.prediction_pairs(cands, 2)
    text = capsys.readouterr().out
    assert set(out) == {'paper', 'camera, pinhole', 'camera, distorted lens'}
    assert text.count('of 2 pairs <= 1.5x CPU (target <= 1.5x)') == 3
