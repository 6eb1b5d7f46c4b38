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
Throughput and peak memory of `extract` on a >= 10^6-message recording.

Writes (once, cached in /tmp/fuzzy_yaw_bench/) a synthetic session with
rosbags' Writer in MCAP and sqlite3: PoseStamped x2 at 100 Hz, a
Detection2DArray and a CameraInfo at 30 Hz, for --seconds (default 4000 s,
1.04 million messages), plus a quarter-length copy to show that peak memory
does not grow with the recording's length. Each measurement runs in its own
subprocess, --repeat times, fast and plain interleaved (the best run is kept and
the spread printed). Memory: peak RSS (getrusage) of the child; base = RSS after
the imports; output = the buffers of the returned Samples arrays; working =
peak - base - output, the memory the extraction needs beyond its result (this
is what must not grow with the recording's length):

  fast   fuzzy_yaw_ros.data.recording.extract_samples (the `extract` command)
  plain  rosbags AnyReader + the generic deserializer on every message
         (deserialization only: no sync or labels, so it flatters plain)

Usage: .venv/bin/python bench/extract.py [--seconds 4000] [--repeat 3] [--storage mcap]
       [--json OUT.json]
"""

import argparse
import json
import math
import os
from pathlib import Path
import struct
import subprocess
import sys
import time

ROOT = Path(__file__).resolve().parents[1]
CACHE = Path('/tmp/fuzzy_yaw_bench')
TOPICS = ('/vicon/uav/uav', '/vicon/ugv/ugv', '/detections', '/camera/camera_info')
NS = 1_000_000_000
T0 = 1_700_000_000 * NS


def generate(path, seconds, storage):
    """Write the synthetic session (poses patched into a serialized template)."""
    sys.path.insert(0, str(ROOT))
    from fuzzy_yaw_ros.data.typestore import default_typestore
    from rosbags.rosbag2 import Writer
    from rosbags.rosbag2.enums import StoragePlugin
    sys.path.insert(0, str(ROOT / 'test'))
    import bagkit

    store = default_typestore()
    pose_tpl = bytearray(bagkit.serialize(bagkit.pose_stamped(0, 0.0, 0.0)))
    # frame_id 'world': stamp at 4, doubles at 28 (22 -> align 8 relative to byte 4).
    assert pose_tpl[16:22] == b'world\x00'
    cam_tpl = bytearray(bagkit.serialize(bagkit.camera_info(0, 640, 480)))
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    tmp = path.with_name(path.name + '.partial')
    if tmp.exists():
        import shutil
        shutil.rmtree(tmp)
    import heapq
    queue = []  # (log time, seq, topic, data): written in receive order, like rosbag2

    def put(log, topic, data):
        heapq.heappush(queue, (log, len(queue) + put.n, topic, data))
        put.n += 1

    put.n = 0

    def flush(until):
        while queue and queue[0][0] <= until:
            log, _, topic, data = heapq.heappop(queue)
            w.write(cons[topic], log, data)

    with Writer(tmp, version=9, storage_plugin=plugin) as w:
        cons = {t: w.add_connection(t, m, typestore=store) for t, m in (
            (TOPICS[0], bagkit.POSE), (TOPICS[1], bagkit.POSE), (TOPICS[2], bagkit.DETECTIONS),
            (TOPICS[3], bagkit.CAMERA_INFO))}
        n_pose = int(seconds * 100)
        det_every = 100 / 30
        next_det = 0.0
        k = 0
        for i in range(n_pose):
            t = T0 + i * 10_000_000
            s = i / 100
            ux, uy, yaw = 0.01 * math.sin(s), 0.01 * math.cos(s), 0.3 * math.sin(s / 50)
            gx, gy = 4 + 2 * math.sin(s / 7), 2 * math.sin(s / 5)
            for topic, (x, y, q) in ((TOPICS[0], (ux, uy, yaw)), (TOPICS[1], (gx, gy, 0.0))):
                buf = bytearray(pose_tpl)
                struct.pack_into('<iI', buf, 4, t // NS, t % NS)
                struct.pack_into('<7d', buf, 28, x, y, 1.0, 0.0, 0.0, math.sin(q / 2),
                                 math.cos(q / 2))
                put(t + 1_000_000, topic, bytes(buf))
            while next_det <= i:
                td = T0 + int(next_det * 10_000_000)
                cx = 320 + 250 * math.sin(k / 40)
                det = bagkit.detection_array(td, [('ugv', 0.9, cx, 240.0, 60.0, 40.0),
                                                  ('person', 0.5, 100.0, 200.0, 20.0, 50.0)])
                cam = bytearray(cam_tpl)
                struct.pack_into('<iI', cam, 4, td // NS, td % NS)
                put(td + 1_500_000, TOPICS[3], bytes(cam))
                put(td + 30_000_000, TOPICS[2], bytes(bagkit.serialize(det)))
                next_det += det_every
                k += 1
            flush(t - 100_000_000)
        flush(2**63)
    tmp.rename(path)


def bag_path(seconds, storage):
    path = CACHE / f'session_{int(seconds)}s_{storage}'
    if not path.exists():
        CACHE.mkdir(parents=True, exist_ok=True)
        t = time.perf_counter()
        generate(path, seconds, storage)
        print(f'generated {path} in {time.perf_counter() - t:.1f} s', file=sys.stderr)
    return path


CHILD = r"""
import json, resource, sys, time
sys.path.insert(0, {root!r})
mode, bag = sys.argv[1], sys.argv[2]
from fuzzy_yaw_ros.data.recording import extract_samples
from rosbags.highlevel import AnyReader
from fuzzy_yaw_ros.data.typestore import default_typestore
default_typestore()


def rss_mb():
    with open('/proc/self/statm') as handle:
        return int(handle.read().split()[1]) * resource.getpagesize() / 2**20


def owned_mb(arrays):
    # Bytes of the buffers behind these arrays, each buffer once (views share).
    seen, total = set(), 0
    for a in arrays:
        owner = a
        while getattr(owner, 'base', None) is not None:
            owner = owner.base
        if id(owner) not in seen:
            seen.add(id(owner))
            total += memoryview(owner).nbytes
    return total / 2**20


base = rss_mb()  # imports done: what both modes start from
t = time.perf_counter()  # imports excluded, for both
if mode == 'fast':
    samples, summary = extract_samples([bag], progress=False)
    n_msgs = summary.bags[0].messages_read
    n_det = summary.detection_frames
    used = len(samples)
    out = owned_mb([samples.features, samples.yaw_deg, samples.boxes, samples.image_size,
                    samples.stamp, samples.stamp_ns])
else:
    topics = {topics!r}
    n_msgs = n_det = 0
    with AnyReader([__import__('pathlib').Path(bag)], default_typestore=default_typestore()) as r:
        cons = [c for c in r.connections if c.topic in topics]
        for con, ts, raw in r.messages(connections=cons):
            msg = r.deserialize(raw, con.msgtype)
            n_msgs += 1
            n_det += con.topic == '/detections'
    used = None
    out = 0.0
dt = time.perf_counter() - t
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(dict(mode=mode, seconds=dt, messages=n_msgs, detections=n_det, used=used,
                      peak_rss_mb=peak, base_rss_mb=base, output_mb=out,
                      working_mb=peak - base - out)))
"""


def measure(mode, bag):
    code = CHILD.format(root=str(ROOT), topics=list(TOPICS))
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    out = subprocess.run([sys.executable, '-c', code, mode, str(bag)], check=True,
                         capture_output=True, text=True, env=env)
    r = json.loads(out.stdout.strip().splitlines()[-1])
    r['msgs_per_s'] = r['messages'] / r['seconds']
    r['dets_per_s'] = r['detections'] / r['seconds']
    return r


def best_of(runs):
    # The fastest run (the machine may be shared), with the spread of all runs.
    best = dict(min(runs, key=lambda r: r['seconds']))
    rates = [r['msgs_per_s'] for r in runs]
    best['runs'] = len(runs)
    best['msgs_per_s_all'] = rates
    best['spread_pct'] = 100 * (max(rates) - min(rates)) / max(rates)
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--seconds', type=float, default=4000.0)
    ap.add_argument('--repeat', type=int, default=3, help='runs per measurement (best is kept)')
    ap.add_argument('--storage', choices=('mcap', 'sqlite3'), action='append',
                    help='only this storage (repeatable; default both)')
    ap.add_argument('--json', metavar='OUT.json')
    args = ap.parse_args()
    results = []
    print(f'{"storage":7s} {"mode":5s} {"length":7s} {"messages":>8s} {"s":>6s} {"msg/s":>9s} '
          f'{"det/s":>8s} {"spread":>6s}  {"peak":>5s} {"base":>5s} {"output":>6s} '
          f'{"working":>7s}  (MB; working = peak - base - output)')
    for storage in args.storage or ('mcap', 'sqlite3'):
        bags = {'full': bag_path(args.seconds, storage),
                'quarter': bag_path(args.seconds / 4, storage)}
        for label in ('full', 'quarter'):
            # Interleaved, so that both modes see the same machine load.
            runs = {'fast': [], 'plain': []}
            for _ in range(args.repeat):
                for mode in ('fast', 'plain'):
                    runs[mode].append(measure(mode, bags[label]))
            for mode in ('fast', 'plain'):
                r = best_of(runs[mode])
                r.update(storage=storage, bag=label)
                results.append(r)
                print(f'{storage:7s} {mode:5s} {label:7s} {r["messages"]:>8d} '
                      f'{r["seconds"]:6.2f} {r["msgs_per_s"]:>9.0f} {r["dets_per_s"]:>8.0f} '
                      f'{r["spread_pct"]:5.1f}%  {r["peak_rss_mb"]:5.0f} {r["base_rss_mb"]:5.0f} '
                      f'{r["output_mb"]:6.1f} {r["working_mb"]:7.1f}', flush=True)
        pick = {(x['mode'], x['bag']): x for x in results if x['storage'] == storage}
        fast_q, fast_f = pick['fast', 'quarter'], pick['fast', 'full']
        print(f'{storage:7s} speed-up fast/plain (full length, best runs): '
              f'{fast_f["msgs_per_s"] / pick["plain", "full"]["msgs_per_s"]:.2f}x; '
              f'fast working memory quarter -> full: {fast_q["working_mb"]:.1f} -> '
              f'{fast_f["working_mb"]:.1f} MB, output {fast_q["output_mb"]:.1f} -> '
              f'{fast_f["output_mb"]:.1f} MB', flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + '\n')


if __name__ == '__main__':
    main()
