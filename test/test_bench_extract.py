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

"""bench/extract.py leaves nothing behind: its recordings live in a private temporary dir."""

import json
import os
from pathlib import Path
import subprocess
import sys

from bench_scripts import load_bench

ROOT = Path(__file__).resolve().parents[1]


def test_extract_bench_generates_into_a_private_temporary_dir_and_removes_it(tmp_path):
    scratch = tmp_path / 'tmp'
    scratch.mkdir()
    out = tmp_path / 'r.json'
    env = dict(os.environ, TMPDIR=str(scratch))
    proc = subprocess.run(
        [sys.executable, str(ROOT / 'bench' / 'extract.py'), '--part', 'images', '--storage',
         'sqlite3', '--image-seconds', '2', '--raw-seconds', '0.5', '--repeat', '1',
         '--json', str(out)], env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert 'generated session_2s_sqlite3_compressed' in proc.stderr
    assert list(scratch.iterdir()) == []  # every recording and the directory gone
    results = json.loads(out.read_text())
    assert {r['recording'] for r in results} == {'no images', 'compressed 60 KB',
                                                 'raw rgb8, 3 files'}
    assert all(r['samples'] > 0 for r in results)


def test_extract_bench_memory_is_the_childs_own_not_the_bench_processs(tmp_path):
    # The bench process may hold hundreds of MB (it generates the recordings); a child's
    # working memory must not include them (getrusage's ru_maxrss survives vfork + exec).
    bench = load_bench('extract')
    bag = bench.bag_path(tmp_path, 2, 'mcap')
    held = bytearray(300 << 20)  # zero pages are not resident until written
    held[::4096] = b'\x01' * len(held[::4096])
    r = bench.measure('fast', bag)
    del held
    assert r['used'] > 0
    assert r['peak_rss_mb'] < 250 and r['working_mb'] < 100, r


def test_extract_bench_jobs_part_runs_warm_and_cold_rounds(tmp_path):
    """Both page-cache states, each round paired, CSVs compared (cold: dropped first)."""
    out = tmp_path / 'j.json'
    proc = subprocess.run(
        [sys.executable, str(ROOT / 'bench' / 'extract.py'), '--part', 'jobs', '--jobs-seconds',
         '2', '--repeat', '1', '--cold-wait', '0', '--work-dir', str(tmp_path / 'w'),
         '--json', str(out)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    results = json.loads(out.read_text())
    assert [r['page_cache'] for r in results] == ['warm', 'cold']
    assert all(r['identical'] and len(r['round_speedups']) == 1 for r in results)
    assert 'page cache cold: -j 1' in proc.stdout
