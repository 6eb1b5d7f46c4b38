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
Throughput and peak memory of `extract`: many small messages, image-heavy recordings, -j.

Every recording is generated into a private temporary directory, removed at
the end (--work-dir DIR keeps them there instead, and reuses them). Each
measurement runs in its own subprocess, --repeat times, interleaved (medians
are kept and the spread printed). Memory: peak RSS of the child (VmHWM: getrusage's
ru_maxrss would carry this bench's own RSS across the child's exec);
base = RSS after the imports; output = the buffers of the returned Samples
arrays; working = peak - base - output (what must not grow with the recording).

1. Message-heavy (--seconds, default 4000 s: 1.04 M messages): PoseStamped x2
   at 100 Hz, a Detection2DArray and a CameraInfo at 30 Hz, and a quarter-length
   copy, each read by
     fast   fuzzy_yaw_ros.data.recording.extract_samples (the `extract` command)
     plain  rosbags AnyReader + the generic deserializer on every message
2. Image-heavy (--image-seconds, default 120 s), MCAP (zstd chunks of 768 KiB with
   CRCs, as rosbag2 writes by default) and sqlite3: the same session without images, with a
   30 Hz sensor_msgs/CompressedImage of 60 KB (incompressible, like JPEG), and
   with a 30 Hz 640x480 rgb8 sensor_msgs/Image (--raw-seconds, split over
   three files). Reported: extract time (in process, imports excluded), MB/s of
   recording, the ratio to the session without images, the same for the wall
   time of the `fuzzy-yaw extract` command, and one read of the same files (cat
   into /dev/null) after dropping them from the page cache (posix_fadvise
   DONTNEED) and warm.
3. -j: `extract --out-dir` of six image-heavy recordings with -j 1 and -j 2
   (CLI wall time and CPU time, --repeat paired rounds in alternating order, every round
   printed with the load; CSVs compared byte for byte), the page cache warm and cold
   (--page-cache; cold: dropped --cold-wait s before every run).

Usage: .venv/bin/python bench/extract.py [--seconds 4000] [--repeat 3] [--storage mcap]
       [--part messages|images|jobs] [--page-cache warm|cold] [--cold-wait S] [--work-dir DIR]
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
TOPICS = ('/vicon/uav/uav', '/vicon/ugv/ugv', '/detections', '/camera/camera_info')
NS = 1_000_000_000
T0 = 1_700_000_000 * NS


IMAGE_TOPICS = {'compressed': ('/camera/image/compressed', 'sensor_msgs/msg/CompressedImage'),
                'raw': ('/camera/image_raw', 'sensor_msgs/msg/Image')}
COMPRESSED_BYTES = 60_000  # a 640x480 JPEG of a textured scene
RAW_W, RAW_H = 640, 480


def _image_template(store, image):
    """Return a serialized image message but its data (stamp at byte 4), and the data size."""
    sys.path.insert(0, str(ROOT / 'test'))
    import bagkit
    import numpy as np
    header = bagkit.header(0, 'camera_optical_frame')
    if image == 'compressed':
        size = COMPRESSED_BYTES
        msg = store.types[IMAGE_TOPICS[image][1]](header=header, format='jpeg',
                                                  data=np.zeros(size, np.uint8))
    else:
        size = RAW_W * RAW_H * 3
        msg = store.types[IMAGE_TOPICS[image][1]](
            header=header, height=RAW_H, width=RAW_W, encoding='rgb8', is_bigendian=0,
            step=RAW_W * 3, data=np.zeros(size, np.uint8))
    raw = bytes(store.serialize_cdr(msg, IMAGE_TOPICS[image][1]))
    return bytearray(raw[:-size]), size


def _image_pixels(image, k, rng):
    """Frame k: random bytes for a JPEG; for rgb8 a moving gradient with sensor noise."""
    import numpy as np
    if image == 'compressed':
        return rng.bytes(COMPRESSED_BYTES)
    x = np.arange(RAW_W, dtype=np.uint16)[None, :, None]
    y = np.arange(RAW_H, dtype=np.uint16)[:, None, None]
    base = ((x + y + 3 * k + np.array([0, 85, 170], np.uint16)) % 256).astype(np.uint8)
    return (base + rng.integers(0, 8, base.shape, dtype=np.uint8)).tobytes()


def session(seconds, image=None):
    """Yield (log time, topic, data) of the synthetic session in receive order."""
    sys.path.insert(0, str(ROOT))
    sys.path.insert(0, str(ROOT / 'test'))
    import heapq
    import bagkit
    from fuzzy_yaw_ros.data.typestore import default_typestore
    import numpy as np
    pose_tpl = bytearray(bagkit.serialize(bagkit.pose_stamped(0, 0.0, 0.0)))
    # frame_id 'world': stamp at 4, doubles at 28 (22 -> align 8 relative to byte 4).
    assert pose_tpl[16:22] == b'world\x00'
    cam_tpl = bytearray(bagkit.serialize(bagkit.camera_info(0, 640, 480)))
    img_tpl, _ = _image_template(default_typestore(), image) if image else (None, 0)
    rng = np.random.default_rng(7)
    queue, seq = [], 0  # (log time, seq, topic, data): in receive order, like rosbag2
    det_every, next_det, k = 100 / 30, 0.0, 0
    for i in range(int(seconds * 100)):
        t = T0 + i * 10_000_000
        s = i / 100
        ux, uy, yaw = 0.01 * math.sin(s), 0.01 * math.cos(s), 0.3 * math.sin(s / 50)
        gx, gy = 4 + 2 * math.sin(s / 7), 2 * math.sin(s / 5)
        out = []
        for topic, (x, y, q) in ((TOPICS[0], (ux, uy, yaw)), (TOPICS[1], (gx, gy, 0.0))):
            buf = bytearray(pose_tpl)
            struct.pack_into('<iI', buf, 4, t // NS, t % NS)
            struct.pack_into('<7d', buf, 28, x, y, 1.0, 0.0, 0.0, math.sin(q / 2),
                             math.cos(q / 2))
            out.append((t + 1_000_000, topic, bytes(buf)))
        while next_det <= i:
            td = T0 + int(next_det * 10_000_000)
            cx = 320 + 250 * math.sin(k / 40)
            det = bagkit.detection_array(td, [('ugv', 0.9, cx, 240.0, 60.0, 40.0),
                                              ('person', 0.5, 100.0, 200.0, 20.0, 50.0)])
            cam = bytearray(cam_tpl)
            struct.pack_into('<iI', cam, 4, td // NS, td % NS)
            out.append((td + 1_500_000, TOPICS[3], bytes(cam)))
            out.append((td + 30_000_000, TOPICS[2], bytes(bagkit.serialize(det))))
            if image:
                frame = bytearray(img_tpl)
                struct.pack_into('<iI', frame, 4, td // NS, td % NS)
                out.append((td + 8_000_000, IMAGE_TOPICS[image][0],
                            bytes(frame) + _image_pixels(image, k, rng)))
            next_det += det_every
            k += 1
        for log, topic, data in out:
            heapq.heappush(queue, (log, seq, topic, data))
            seq += 1
        while queue and queue[0][0] <= t - 100_000_000:
            log, _, topic, data = heapq.heappop(queue)
            yield log, topic, data
    while queue:
        log, _, topic, data = heapq.heappop(queue)
        yield log, topic, data


def generate(path, seconds, storage, image=None, split=1, chunk_zstd=False):
    """
    Write the synthetic session as a rosbag2 directory (poses patched into templates).

    image: None, 'compressed' or 'raw' (a 30 Hz camera stream beside the
    detections); split: that many storage files, one after the other in time
    (written as parts, then joined under one metadata.yaml as rosbag2 splits);
    chunk_zstd: MCAP chunks zstd-compressed, 768 KiB (rosbag2's default writer: rechunk).
    """
    import shutil
    sys.path.insert(0, str(ROOT / 'test'))
    import bagkit
    from fuzzy_yaw_ros.data.typestore import default_typestore
    from rosbags.rosbag2 import Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
    store = default_typestore()
    types = [(TOPICS[0], bagkit.POSE), (TOPICS[1], bagkit.POSE), (TOPICS[2], bagkit.DETECTIONS),
             (TOPICS[3], bagkit.CAMERA_INFO)] + ([IMAGE_TOPICS[image]] if image else [])
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    tmp = path.with_name(path.name + '.partial')
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    parts, writer, cons = [], None, {}
    edge = [T0 + (i + 1) * int(seconds * NS) // split for i in range(split)]
    try:
        for log, topic, data in session(seconds, image):
            while writer is None or (log >= edge[len(parts) - 1] and len(parts) < split):
                if writer is not None:
                    writer.close()
                parts.append(tmp / f'part{len(parts)}')
                writer = Writer(parts[-1], version=9, storage_plugin=plugin)
                if chunk_zstd and storage == 'mcap':
                    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
                writer.open()
                cons = {t: writer.add_connection(t, m, typestore=store) for t, m in types}
            writer.write(cons[topic], log, data)
    finally:
        if writer is not None:
            writer.close()
    _join_parts(parts, tmp)
    if chunk_zstd and storage == 'mcap':
        for f in storage_files(tmp):
            rechunk(f)
    tmp.rename(path)


def rechunk(path, chunk_size=768 * 1024):
    """
    Rewrite an MCAP file as rosbag2's writer lays it out: zstd chunks of 768 KiB, with CRCs.

    (The defaults of mcap::McapWriterOptions, which rosbag2's MCAP storage uses; rosbags
    writes 1 MiB chunks without CRCs.) A raw camera frame is bigger than a chunk, so it
    closes the chunk it is written into.
    """
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer as McapWriter
    tmp = path.with_name(path.name + '.rechunk')
    with open(path, 'rb') as src, open(tmp, 'wb') as dst:
        reader = make_reader(src)
        header, summary = reader.get_header(), reader.get_summary()
        writer = McapWriter(dst, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        writer.start(profile=header.profile, library=header.library)
        schemas = {sid: writer.register_schema(s.name, s.encoding, s.data)
                   for sid, s in summary.schemas.items()}
        channels = {cid: writer.register_channel(c.topic, c.message_encoding,
                                                 schemas.get(c.schema_id, 0), c.metadata)
                    for cid, c in summary.channels.items()}
        for _, channel, message in reader.iter_messages(log_time_order=False):
            writer.add_message(channels[channel.id], message.log_time, message.data,
                               message.publish_time, message.sequence)
        writer.finish()
    tmp.replace(path)


def _join_parts(parts, dest):
    """Move the parts' storage files into `dest` under one metadata.yaml, in order."""
    import yaml
    infos, files = [], []
    for i, part in enumerate(parts):
        info = yaml.safe_load((part / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
        for rel in info['relative_file_paths']:
            name = f'{dest.name.removesuffix(".partial")}_{i}{Path(rel).suffix}'
            (part / rel).rename(dest / name)
            files.append(name)
        infos.append(info)
        for f in part.iterdir():
            f.unlink()
        part.rmdir()
    meta = dict(infos[0])
    meta['relative_file_paths'] = files
    meta['message_count'] = sum(i['message_count'] for i in infos)
    start = infos[0]['starting_time']['nanoseconds_since_epoch']
    last = infos[-1]
    meta['duration'] = {'nanoseconds': last['starting_time']['nanoseconds_since_epoch']
                        + last['duration']['nanoseconds'] - start}
    counts = {}
    for info in infos:
        for t in info['topics_with_message_count']:
            counts[t['topic_metadata']['name']] = counts.get(t['topic_metadata']['name'], 0) \
                + t['message_count']
    meta['topics_with_message_count'] = [dict(t, message_count=counts[t['topic_metadata']['name']])
                                         for t in infos[0]['topics_with_message_count']]
    meta['files'] = [dict(f, path=files[k]) for k, f in
                     enumerate(f for info in infos for f in info.get('files', []))]
    (dest / 'metadata.yaml').write_text(yaml.safe_dump({'rosbag2_bagfile_information': meta}))


def bag_path(work, seconds, storage, image=None, split=1, chunk_zstd=False):
    """Return the generated recording in `work`, writing it if it is not there yet."""
    tag = f'{image or "noimage"}_{split}f' + ('_zstd' if chunk_zstd else '')
    path = work / f'session_{int(seconds)}s_{storage}_{tag}'
    if not path.exists():
        t = time.perf_counter()
        generate(path, seconds, storage, image, split, chunk_zstd)
        print(f'generated {path.name} ({du_mb(path):.0f} MB) in '
              f'{time.perf_counter() - t:.1f} s', file=sys.stderr, flush=True)
    return path


def storage_files(path):
    """List the recording's storage files."""
    return sorted(p for p in path.iterdir() if p.suffix in ('.mcap', '.db3'))


def du_mb(path):
    """Size of the storage files, MB (10^6 bytes)."""
    return sum(f.stat().st_size for f in storage_files(path)) / 1e6


CHILD = r"""
import json, resource, sys, time
sys.path.insert(0, {root!r})
mode, bag = sys.argv[1], sys.argv[2]
from fuzzy_yaw_ros.data.recording import extract_samples
from rosbags.highlevel import AnyReader
from fuzzy_yaw_ros.data.typestore import default_typestore
from fuzzy_yaw_ros.allocator import keep_chunk_buffers
default_typestore()
keep_chunk_buffers()  # as the fuzzy-yaw process does (entry.py)


def rss_mb():
    with open('/proc/self/statm') as handle:
        return int(handle.read().split()[1]) * resource.getpagesize() / 2**20


def peak_rss_mb():
    # This process's own peak (VmHWM): getrusage's ru_maxrss also counts the parent's RSS,
    # which the kernel carries across a vfork + exec, as subprocess starts this child.
    with open('/proc/self/status') as handle:
        line = next(x for x in handle if x.startswith('VmHWM:'))
    return int(line.split()[1]) / 1024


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
peak = peak_rss_mb()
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


def messages_part(args, work):
    """Part 1: the message-heavy session, fast vs plain, full vs quarter length."""
    results = []
    print(f'{"storage":7s} {"mode":5s} {"length":7s} {"messages":>8s} {"s":>6s} {"msg/s":>9s} '
          f'{"det/s":>8s} {"spread":>6s}  {"peak":>5s} {"base":>5s} {"output":>6s} '
          f'{"working":>7s}  (MB; working = peak - base - output)')
    for storage in args.storage or ('mcap', 'sqlite3'):
        bags = {'full': bag_path(work, args.seconds, storage),
                'quarter': bag_path(work, args.seconds / 4, storage)}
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
    return results


def read_once(path, cold):
    """Seconds to read the recording's files once; cold: dropped from the page cache first."""
    dropped, total = True, 0.0
    for f in storage_files(path):
        fd = os.open(f, os.O_RDONLY)
        try:
            if cold:
                try:
                    os.posix_fadvise(fd, 0, 0, os.POSIX_FADV_DONTNEED)
                except (AttributeError, OSError):
                    dropped = False
            t = time.perf_counter()
            while os.read(fd, 1 << 20):
                pass
            total += time.perf_counter() - t
        finally:
            os.close(fd)
    return total, dropped


def median(values):
    v = sorted(values)
    return v[len(v) // 2] if len(v) % 2 else (v[len(v) // 2 - 1] + v[len(v) // 2]) / 2


def cli_wall(bag, out):
    """Seconds of `fuzzy-yaw extract BAG` as a user runs it (process start to exit)."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    t = time.perf_counter()
    subprocess.run([sys.executable, '-m', 'fuzzy_yaw_ros', 'extract', str(bag), '--out',
                    str(out), '-j', '1'], check=True, env=env, cwd=ROOT, capture_output=True)
    return time.perf_counter() - t


def images_part(args, work):
    """Part 2: image-heavy recordings against the same session without images."""
    results = []
    print(f'{"storage":7s} {"recording":22s} {"MB":>7s} {"extract s":>9s} {"MB/s":>7s} '
          f'{"x no-img":>8s} {"working MB":>10s} {"cat cold MB/s":>13s} {"cat warm MB/s":>13s}'
          '  CLI wall (x no-img)')
    for storage in args.storage or ('mcap', 'sqlite3'):
        bags = {'no images': bag_path(work, args.image_seconds, storage, None, 1, True),
                'compressed 60 KB': bag_path(work, args.image_seconds, storage, 'compressed',
                                             1, True),
                'raw rgb8, 3 files': bag_path(work, args.raw_seconds, storage, 'raw', 3, True)}
        runs = {k: [] for k in bags}
        walls = {k: [] for k in bags}
        reads = {k: {'cold': [], 'warm': []} for k in bags}
        for _ in range(args.repeat):  # interleaved: every recording sees the same load
            for label, bag in bags.items():
                dt, dropped = read_once(bag, cold=True)
                reads[label]['cold'].append(dt)
                reads[label]['warm'].append(read_once(bag, cold=False)[0])
                runs[label].append(measure('fast', bag))
                walls[label].append(cli_wall(bag, work / 'wall.csv'))
        base = median([r['seconds'] for r in runs['no images']])
        base_wall = median(walls['no images'])
        for label, bag in bags.items():
            mb = du_mb(bag)
            sec = median([r['seconds'] for r in runs[label]])
            raw_ratio = sec / base if label == 'compressed 60 KB' else None
            wall = median(walls[label])
            wall_ratio = wall / base_wall if label == 'compressed 60 KB' else None
            r = {'storage': storage, 'recording': label, 'mb': mb, 'seconds': sec,
                 'seconds_all': [x['seconds'] for x in runs[label]], 'mb_per_s': mb / sec,
                 'ratio_to_no_images': raw_ratio, 'cli_wall_s': wall,
                 'cli_wall_ratio_to_no_images': wall_ratio,
                 'working_mb': max(x['working_mb'] for x in runs[label]),
                 'peak_rss_mb': max(x['peak_rss_mb'] for x in runs[label]),
                 'cat_cold_mb_per_s': mb / median(reads[label]['cold']),
                 'cat_warm_mb_per_s': mb / median(reads[label]['warm']),
                 'page_cache_dropped': dropped, 'samples': runs[label][0]['used']}
            results.append(r)
            ratio = f'{raw_ratio:.2f}x' if raw_ratio else ''
            wall_text = f'{wall:6.2f} s' + (f' {wall_ratio:.2f}x' if wall_ratio else '')
            print(f'{storage:7s} {label:22s} {mb:7.0f} {sec:9.3f} {mb / sec:7.0f} {ratio:>8s} '
                  f'{r["working_mb"]:10.1f} {r["cat_cold_mb_per_s"]:13.0f} '
                  f'{r["cat_warm_mb_per_s"]:13.0f}  {wall_text}', flush=True)
    return results


def jobs_part(args, work):
    """
    Part 3: `extract --out-dir` of six image-heavy recordings, -j 1 against -j 2.

    Paired rounds: each round runs both, in alternating order (ABBA); every round is printed
    with its CPU time (the command and its workers) and the load average, then the medians
    and how many rounds reach 1.6x. --page-cache warm: the six files are read into the page
    cache first (and read through it by every run); cold: before every run they are dropped
    from it (posix_fadvise DONTNEED) and --cold-wait seconds pass, so that a virtual
    machine's host has taken the freed memory back, as for a recording not read for a while.
    """
    import filecmp
    import shutil
    one = bag_path(work, args.jobs_seconds, 'mcap', 'compressed', 1, True)
    bags = [one]
    for i in range(1, 6):  # six recordings (copies: the same work each)
        copy = work / f'{one.name}_copy{i}'
        if not copy.exists():
            shutil.copytree(one, copy)
        bags.append(copy)
    out = []
    for cache in args.page_cache or ('warm', 'cold'):
        out.append(_jobs_rounds(args, work, bags, cache))
    names = sorted(p.name for p in (work / 'jobs1').iterdir())
    same = names == sorted(p.name for p in (work / 'jobs2').iterdir()) and all(
        filecmp.cmp(work / 'jobs1' / n, work / 'jobs2' / n, shallow=False) for n in names)
    print(f'  CSVs byte-identical: {same}', flush=True)
    for r in out:
        r.update(identical=same, mb_each=du_mb(one))
    return out


def _jobs_rounds(args, work, bags, cache):
    """--repeat paired rounds of -j 1 and -j 2 with the page cache `cache` (warm or cold)."""
    walls, cpus = {1: [], 2: []}, {1: [], 2: []}
    print(f'extract --out-dir, 6 recordings of {du_mb(bags[0]):.0f} MB (MCAP, compressed '
          f'images), -j 1 and -j 2, {args.repeat} paired rounds, page cache {cache}'
          + (f' ({args.cold_wait:g} s after dropping them)' if cache == 'cold' else '')
          + f'; load average {os.getloadavg()[0]:.2f} at the start', flush=True)
    if cache == 'warm':
        for bag in bags:
            read_once(bag, cold=False)
    for r in range(args.repeat):
        for jobs in ((1, 2) if r % 2 == 0 else (2, 1)):
            if cache == 'cold':
                drop_from_page_cache(bags)
                time.sleep(args.cold_wait)
            wall, cpu = _extract_out_dir(bags, work / f'jobs{jobs}', jobs)
            walls[jobs].append(wall)
            cpus[jobs].append(cpu)
        print(f'  round {r + 1}: -j 1 {walls[1][-1]:.2f} s (CPU {cpus[1][-1]:.2f} s), -j 2 '
              f'{walls[2][-1]:.2f} s (CPU {cpus[2][-1]:.2f} s): '
              f'{walls[1][-1] / walls[2][-1]:.2f}x; load {os.getloadavg()[0]:.2f}', flush=True)
    w1, w2 = median(walls[1]), median(walls[2])
    ratios = [a / b for a, b in zip(walls[1], walls[2])]
    print(f'  page cache {cache}: -j 1 {w1:.2f} s, -j 2 {w2:.2f} s (medians of {args.repeat}): '
          f'{w1 / w2:.2f}x; rounds {min(ratios):.2f}-{max(ratios):.2f}x, '
          f'{sum(x >= 1.6 for x in ratios)} of {len(ratios)} >= 1.6x; CPU medians '
          f'{median(cpus[1]):.2f} / {median(cpus[2]):.2f} s; load average '
          f'{os.getloadavg()[0]:.2f} at the end', flush=True)
    return {'part': 'jobs', 'page_cache': cache, 'recordings': 6, 'j1_s': walls[1],
            'j2_s': walls[2], 'j1_cpu_s': cpus[1], 'j2_cpu_s': cpus[2], 'speedup': w1 / w2,
            'round_speedups': ratios}


def drop_from_page_cache(bags):
    """Drop the recordings' files from the page cache (posix_fadvise DONTNEED; clean pages)."""
    for bag in bags:
        for f in storage_files(bag):
            fd = os.open(f, os.O_RDONLY)
            try:
                os.posix_fadvise(fd, 0, 0, os.POSIX_FADV_DONTNEED)
            except (AttributeError, OSError):
                pass
            finally:
                os.close(fd)


def _extract_out_dir(bags, out, jobs):
    """(wall s, CPU s of the command and its workers) of one `extract --out-dir` run."""
    import resource
    import shutil
    shutil.rmtree(out, ignore_errors=True)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run([sys.executable, '-m', 'fuzzy_yaw_ros', 'extract', *map(str, bags),
                    '--out-dir', str(out), '-j', str(jobs)], check=True, env=env, cwd=ROOT,
                   capture_output=True)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--seconds', type=float, default=4000.0,
                    help='length of the message-heavy session (part 1)')
    ap.add_argument('--image-seconds', type=float, default=120.0,
                    help='length of the sessions with and without compressed images')
    ap.add_argument('--raw-seconds', type=float, default=20.0,
                    help='length of the session with raw rgb8 images')
    ap.add_argument('--jobs-seconds', type=float, default=40.0,
                    help='length of each of the six recordings of the -j part')
    ap.add_argument('--repeat', type=int, default=3, help='runs per measurement')
    ap.add_argument('--storage', choices=('mcap', 'sqlite3'), action='append',
                    help='only this storage (repeatable; default both)')
    ap.add_argument('--part', choices=('messages', 'images', 'jobs'), action='append',
                    help='only this part (repeatable; default all)')
    ap.add_argument('--work-dir', type=Path, metavar='DIR',
                    help='keep the generated recordings in DIR (and reuse them); default: a '
                    'private temporary directory, removed at the end')
    ap.add_argument('--page-cache', choices=('warm', 'cold'), action='append',
                    help='part 3: the recordings in the page cache, or dropped before every '
                    'run (repeatable; default both)')
    ap.add_argument('--cold-wait', type=float, default=20.0, metavar='S',
                    help='part 3, cold: seconds between dropping the files and the run')
    ap.add_argument('--json', metavar='OUT.json')
    args = ap.parse_args()
    import tempfile
    parts = {'messages': messages_part, 'images': images_part, 'jobs': jobs_part}
    with tempfile.TemporaryDirectory(prefix='fuzzy_yaw_bench_') as tmp:
        work = args.work_dir or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        results = []
        for name in args.part or parts:
            results += parts[name](args, work)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + '\n')


if __name__ == '__main__':
    main()
