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
Wall time of `fuzzy-yaw benchmark` on a synthetic ~6,000-sample CSV (all seven models).

Target (issue 5): under 2 minutes on the development machine. Run:
    .venv/bin/python bench/bench_benchmark.py [N]
"""

import argparse
import json
import os
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', 'test'))
sys.path.insert(0, os.path.join(HERE, '..'))   # works without the editable install too

from fuzzy_yaw_ros.cli import main  # noqa: E402
from synthetic import write_csv  # noqa: E402


def run(n=6000):
    with tempfile.TemporaryDirectory() as tmp:
        csv = write_csv(os.path.join(tmp, 'samples.csv'), n=n, seed=1)
        out = os.path.join(tmp, 'bench')
        t0 = time.perf_counter()
        rc = main(['benchmark', '--csv', csv, '--out', out])
        wall = time.perf_counter() - t0
        if rc:
            raise SystemExit(rc)
        doc = json.load(open(os.path.join(out, 'results.json')))
    print(f'\n{n} samples, 5 splits, 7 models: {wall:.1f} s wall in all '
          f"(models {doc['protocol']['elapsed_s']['models']:.1f} s)")
    for name, s in doc['summary'].items():
        print(f"  {name:8s} fit {s['fit_s']['mean']:.3f} s/split  "
              f"inference {s['infer_ms_per_sample']['mean'] * 1e3:.2f} us/sample")


if __name__ == '__main__':
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('n', nargs='?', type=int, default=6000,
                    help='synthetic samples (default 6000)')
    run(ap.parse_args().n)
