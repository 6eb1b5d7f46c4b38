"""Throughput and peak memory of `extract` on a >= 10^6-message recording.

Writes (once, cached in /tmp/fuzzy_yaw_bench/) a synthetic session with
rosbags' Writer in MCAP and sqlite3: PoseStamped x2 at 100 Hz, a
Detection2DArray and a CameraInfo at 30 Hz, for --seconds (default 4000 s,
1.04 million messages), plus a quarter-length copy to show that peak memory
does not grow with the recording's length. Each measurement runs in its own
subprocess (peak RSS from getrusage):

  fast   fuzzy_yaw_ros.data.recording.extract_samples (the `extract` command)
  plain  rosbags AnyReader + the generic deserializer on every message
         (deserialization only: no sync or labels, so it flatters plain)

Usage: .venv/bin/python bench/extract.py [--seconds 4000] [--json OUT.json]
"""

import argparse
import json
import math
import os
import struct
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CACHE = Path('/tmp/fuzzy_yaw_bench')
TOPICS = ('/vicon/uav/uav', '/vicon/ugv/ugv', '/detections', '/camera/camera_info')
NS = 1_000_000_000
T0 = 1_700_000_000 * NS


def generate(path, seconds, storage):
    """Write the synthetic session (poses patched into a serialized template)."""
    sys.path.insert(0, str(ROOT))
    from rosbags.rosbag2 import Writer
    from rosbags.rosbag2.enums import StoragePlugin

    from fuzzy_yaw_ros.data.typestore import default_typestore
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


CHILD = r'''
import json, resource, sys, time
sys.path.insert(0, {root!r})
mode, bag = sys.argv[1], sys.argv[2]
from fuzzy_yaw_ros.data.recording import extract_samples
from rosbags.highlevel import AnyReader
from fuzzy_yaw_ros.data.typestore import default_typestore
default_typestore()
t = time.perf_counter()  # imports excluded, for both
if mode == 'fast':
    samples, summary = extract_samples([bag], progress=False)
    n_msgs = summary['bags'][0]['messages_read']
    n_det = summary['detection_frames']
    used = len(samples)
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
dt = time.perf_counter() - t
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(dict(mode=mode, seconds=dt, messages=n_msgs, detections=n_det, used=used,
                      peak_rss_mb=rss)))
'''


def measure(mode, bag):
    code = CHILD.format(root=str(ROOT), topics=list(TOPICS))
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    out = subprocess.run([sys.executable, '-c', code, mode, str(bag)], check=True,
                         capture_output=True, text=True, env=env)
    r = json.loads(out.stdout.strip().splitlines()[-1])
    r['msgs_per_s'] = r['messages'] / r['seconds']
    r['dets_per_s'] = r['detections'] / r['seconds']
    return r


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=4000.0)
    ap.add_argument('--json', metavar='OUT.json')
    args = ap.parse_args()
    results = []
    for storage in ('mcap', 'sqlite3'):
        big = bag_path(args.seconds, storage)
        small = bag_path(args.seconds / 4, storage)
        for mode, bag, label in (('fast', big, 'full'), ('plain', big, 'full'),
                                 ('fast', small, 'quarter')):
            r = measure(mode, bag)
            r.update(storage=storage, bag=label)
            results.append(r)
            print(f'{storage:7s} {mode:5s} {label:7s} {r["messages"]:>8d} msgs '
                  f'{r["seconds"]:6.2f} s  {r["msgs_per_s"]:>9.0f} msg/s  '
                  f'{r["dets_per_s"]:>8.0f} det/s  peak RSS {r["peak_rss_mb"]:.0f} MB', flush=True)
        fast = next(x for x in results if x['storage'] == storage and x['mode'] == 'fast')
        plain = next(x for x in results if x['storage'] == storage and x['mode'] == 'plain')
        print(f'{storage:7s} speed-up fast/plain: {fast["msgs_per_s"] / plain["msgs_per_s"]:.2f}x')
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + '\n')


if __name__ == '__main__':
    main()
