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

"""`fuzzy-yaw simulate`, `info` and `extract`: options in, SimConfig or RecordingConfig out."""

import argparse
import json
import math
from pathlib import Path
import sys
from typing import Any

import numpy as np

from . import argtypes
from .argtypes import add_force_argument, paths
from .options import add_read_limit_argument, add_source_arguments
from ..atomic import all_or_none, atomic_open, atomic_write_text
from ..data.csv_io import write_samples_csv
from ..data.simulator import LENS_MODELS, SimConfig, simulate, write_bag, write_truth_csv
from ..data.sources import config_from_args, load_recordings, max_message_bytes, SAMPLE_INPUTS
from ..errors import SettingsError
from ..outdir import check_out_dir, write_marker
from ..progress import terminal_progress


def register(subparsers: Any) -> None:
    """Add `fuzzy-yaw simulate`, `info` and `extract`."""
    _register_simulate(subparsers)
    p = subparsers.add_parser('info', help="a recording's topics, types, counts and time range")
    p.add_argument('bags', nargs='+', metavar='BAG',
                   help='rosbag2 directories (sqlite3 or MCAP) or .mcap files')
    p.add_argument('--salvage', action='store_true',
                   help='read a damaged recording up to the damage and say what was lost')
    add_read_limit_argument(p)
    p.set_defaults(func=cmd_info)

    p = subparsers.add_parser(
        'extract', help='labelled samples CSV from recordings (detections + motion capture)')
    add_source_arguments(p, csv=False)
    out = p.add_mutually_exclusive_group(required=True)
    out.add_argument('--out', metavar='SAMPLES.csv',
                     help='output samples CSV (docs/conventions.md), written atomically')
    out.add_argument('--out-dir', metavar='DIR',
                     help='one samples CSV per recording instead, DIR/<recording name>.csv '
                     '(DIR is created and marked as an extract output; a folder another '
                     'command or a user made needs --force; fit --csv reads several): how '
                     'a cluster job array extracts an archive (docs/performance.md)')
    p.add_argument('--summary-json', metavar='SUMMARY.json',
                   help='also write the extraction summary (counts, stamps) as JSON')
    add_force_argument(p, '--out-dir', 'write into')
    p.set_defaults(func=cmd_extract,
                   **paths(inputs=SAMPLE_INPUTS, outputs=('out', 'out_dir', 'summary_json'),
                           directories=('out_dir',)))


def cmd_info(args: Any) -> None:
    from ..data.bag import scan_topics
    from ..data.bag.text import lost_text
    from ..data.recording import format_stamp_ns
    for i, path in enumerate(args.bags):
        scan = scan_topics(path, progress=terminal_progress(),
                           max_message_bytes=max_message_bytes(args), salvage=args.salvage)
        if i:
            print()
        starts = [s.first_ns for s in scan.stats.values() if s.first_ns is not None]
        ends = [s.last_ns for s in scan.stats.values() if s.last_ns is not None]
        total = scan.messages_read
        span = (f'{format_stamp_ns(min(starts))}..{format_stamp_ns(max(ends))} s '
                f'({(max(ends) - min(starts)) / 1e9:.3f}'
                f' s)') if starts else 'empty'
        infos = scan.topics
        print(f'{scan.path}: {scan.storage}, {scan.files} file(s), compression '
              f'{scan.compression}, {len(infos)} topics, {total} messages, time {span}')
        width = max([len(t.name) for t in infos] + [5])
        twidth = max([len(t.msgtype) for t in infos] + [4])
        print(f'  {"topic":<{width}}  {"type":<{twidth}}  {"count":>7}  '
              f'{"first (s)":>20}  {"last (s)":>20}  definition')
        for t in infos:
            s = scan.stats[t.name]
            print(f'  {t.name:<{width}}  {t.msgtype:<{twidth}}  {s.messages:>7}  '
                  f'{format_stamp_ns(s.first_ns):>20}  {format_stamp_ns(s.last_ns):>20}  '
                  f'{t.definition}')
        declared = scan.messages_declared
        for note in scan.notes:
            print(f'  note: {note}')
        if scan.loss:
            print(f'  salvage: reading stopped early ({scan.loss}); {total} messages read, '
                  f'{lost_text(total, declared, scan.counts_indexed)}')
        elif total < declared:
            print(f'  not read: {declared - total} of the {declared} messages the recording '
                  f'declares')


def cmd_extract(args: Any) -> None:
    if args.out_dir:
        return _extract_each(args)
    samples, summary = load_recordings(args, progress=terminal_progress())
    with all_or_none():
        write_samples_csv(args.out, samples)
        if args.summary_json:
            atomic_write_text(args.summary_json, json.dumps(summary.as_dict(), indent=2) + '\n')
    print(f'{len(samples)} samples from {len(args.bags)} recording(s) -> {args.out}')


def _extract_each(args):
    """Write one CSV per recording (extract --out-dir), the recordings in -j workers."""
    from ..data.jobs import csv_names, extract_each, join_summaries
    from ..data.summary import format_summary
    check_out_dir(args.out_dir, 'extract', args.force, '--out-dir', 'write into')
    names = csv_names(args.bags)
    parts = extract_each(args.bags, config_from_args(args), max_message_bytes(args), args.jobs,
                         terminal_progress(), as_csv=True)
    summary = join_summaries([s for _, s in parts])
    print(format_summary(summary), file=sys.stderr)
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with all_or_none():
        write_marker(out, 'extract')   # first: a job array's other tasks see whose it is
        for name, (text, _) in zip(names, parts):
            with atomic_open(out / name, 'w', newline='') as handle:
                handle.write(text)
        if args.summary_json:
            atomic_write_text(args.summary_json, json.dumps(summary.as_dict(), indent=2) + '\n')
    print(f'{summary.used} samples from {len(args.bags)} recording(s) -> {out}/ '
          f'({", ".join(names)})')


# --- simulate ------------------------------------------------------------------------

LENS_COEFFICIENTS = {'plumb_bob': 'K1 K2 P1 P2 K3',
                     'rational_polynomial': 'K1 K2 P1 P2 K3 K4 K5 K6',
                     'equidistant': 'K1 K2 K3 K4'}


def scene_from_args(args: Any) -> dict[str, Any]:
    """Return SimConfig keyword arguments of the scene options (add_scene_arguments)."""
    if args.focal_px is not None and args.hfov_deg is not None:
        raise SettingsError('give either --focal-px or --hfov-deg, not both')
    lens = args.lens
    distortion = (0.0,) * LENS_MODELS[lens] if args.distortion is None else tuple(args.distortion)
    if len(distortion) != LENS_MODELS[lens]:
        raise SettingsError(f'--distortion: {lens} takes {LENS_MODELS[lens]} coefficients '
                            f'({LENS_COEFFICIENTS[lens]}), got {len(distortion)}')
    if args.focal_px is not None:
        focal = args.focal_px
    else:
        hfov = 60.0 if args.hfov_deg is None else args.hfov_deg
        top = 230.0 if lens == 'equidistant' else 179.0
        if not 1.0 <= hfov < top:
            raise SettingsError(f'--hfov-deg must be in [1, {top:g}) for {lens}')
        half = math.radians(hfov) / 2.0      # equidistant: r = f theta; else r = f tan theta
        focal = args.image_size[0] / 2.0 / (half if lens == 'equidistant' else math.tan(half))
    values = [args.seconds, args.uav_heading_deg, args.camera_pitch_deg,
              args.camera_yaw_offset_deg, focal, args.pixel_noise, args.miss_rate,
              args.pose_noise_mm, args.camera_clock_offset_ms, args.false_positive_rate,
              args.hover_jitter_mm, args.start_epoch, *args.uav_position, *args.ugv_size,
              *args.range, *args.latency_ms, *distortion, *args.arena_size,
              *args.camera_offset, args.attitude_wander_deg]
    if not all(math.isfinite(v) for v in values):
        raise SettingsError('numeric options must be finite')
    return {
        'seconds': args.seconds, 'seed': args.seed, 'start_epoch': args.start_epoch,
        'arena_size': tuple(args.arena_size), 'uav_position': tuple(args.uav_position),
        'uav_heading_deg': args.uav_heading_deg, 'hover_jitter_mm': args.hover_jitter_mm,
        'camera_pitch_deg': args.camera_pitch_deg,
        'camera_yaw_offset_deg': args.camera_yaw_offset_deg,
        'image_size': tuple(args.image_size), 'focal_px': focal,
        'distortion': distortion, 'distortion_model': lens,
        'camera_offset_m': tuple(args.camera_offset),
        'attitude_jitter_deg': args.attitude_wander_deg,
        'ugv_size': tuple(args.ugv_size), 'range_m': tuple(args.range),
        'pose_noise_mm': args.pose_noise_mm, 'pixel_noise_px': args.pixel_noise,
        'miss_rate': args.miss_rate, 'latency_ms': tuple(args.latency_ms),
        'camera_clock_offset_ms': args.camera_clock_offset_ms, 'distractors': args.distractors,
        'false_positive_rate': args.false_positive_rate}


def sim_config_from_args(args: Any) -> SimConfig:
    """Return SimConfig from the `simulate` arguments (a recording's: sources.config_from_args)."""
    scene = scene_from_args(args)
    if not math.isfinite(args.uav_heading_drift_deg_s):
        raise SettingsError('numeric options must be finite')
    topics = {'detections': args.detections_topic, 'roi': args.roi_topic,
              'camera_info': args.camera_info_topic, 'uav_pose': args.uav_pose_topic,
              'ugv_pose': args.ugv_pose_topic}
    return SimConfig(
        **scene, uav_heading_drift_deg_s=args.uav_heading_drift_deg_s,
        pose_type=args.pose_type, empty_frames=not args.no_empty_frames,
        detection_array=not args.roi_only, roi=args.roi or args.roi_only,
        camera_info_every=args.camera_info_every, topics=topics).validate()


def cmd_simulate(args: Any) -> None:
    cfg = sim_config_from_args(args)
    sim = simulate(cfg)
    counts = write_bag(sim, args.out, args.storage, args.compression, args.force,
                       progress=terminal_progress(), tf_static=args.tf_static)
    n_det = int(np.isfinite(sim.ugv_box[:, 0]).sum())
    print(f'simulated {cfg.seconds:g} s (seed {cfg.seed}) -> {args.out} ({args.storage})')
    for topic, count in counts.items():
        print(f'  {topic}: {count} messages')
    print(f'  {len(sim.frame_t)} camera frames, {n_det} with a UGV detection '
          f'({len(sim.frame_t) - n_det} out of view, clipped or missed)')
    if sim.beyond_lens_frames:
        print(f'  {sim.beyond_lens_frames} frames with the UGV partly past the lens field '
              f'(where its distortion folds back): not imaged')
    if n_det:
        b = sim.truth_bearing_deg[np.isfinite(sim.ugv_box[:, 0])]
        print(f'  true bearing of detections: {b.min():+.1f} .. {b.max():+.1f} deg '
              f'(positive = right), camera yaw offset {cfg.camera_yaw_offset_deg:g} deg')
    if args.truth_csv:
        write_truth_csv(sim, args.truth_csv)
        print(f'  ground truth of {n_det} detections -> {args.truth_csv}')


def add_scene_arguments(p: Any, d: SimConfig) -> None:
    """
    Return the arena, camera, lens and detector options (defaults from SimConfig `d`).

    Shared by `simulate` and `fly`, whose scene is the same; scene_from_args reads them.
    """
    p.add_argument('--seconds', type=float, default=d.seconds, help='session length (s)')
    p.add_argument('--seed', type=argtypes.seed, default=d.seed)
    p.add_argument('--start-epoch', type=float, default=d.start_epoch, metavar='SEC',
                   help='UNIX time of the session start (fixed so output is reproducible)')
    p.add_argument('--arena-size', type=float, nargs=2, default=d.arena_size, metavar=('X', 'Y'))
    p.add_argument('--uav-position', type=float, nargs=3, default=d.uav_position,
                   metavar=('X', 'Y', 'Z'), help='hover set point in the world frame (m)')
    p.add_argument('--uav-heading-deg', type=float, default=d.uav_heading_deg,
                   help='UAV heading, CCW from world +x')
    p.add_argument('--hover-jitter-mm', type=float, default=d.hover_jitter_mm)
    p.add_argument('--camera-pitch-deg', '--camera-pitch', type=float,
                   default=d.camera_pitch_deg, metavar='DEG',
                   help='camera pitched down by this angle (degrees)')
    p.add_argument('--camera-yaw-offset-deg', type=float, default=d.camera_yaw_offset_deg,
                   help='camera mounting yaw on the body, CCW-positive (pass the same value '
                   'to extract as --camera-yaw-offset)')
    p.add_argument('--image-size', type=int, nargs=2, default=d.image_size, metavar=('W', 'H'))
    p.add_argument('--focal-px', type=float, default=None, help='focal length (pixels)')
    p.add_argument('--hfov-deg', '--hfov', type=float, default=None, metavar='DEG',
                   help='horizontal field of view (degrees, default 60)')
    p.add_argument('--lens', choices=tuple(LENS_MODELS), default=d.distortion_model,
                   help='lens (CameraInfo distortion model): plumb_bob (default), '
                   'rational_polynomial, or equidistant (fisheye, r = f theta: --hfov-deg up '
                   'to 230)')
    p.add_argument('--distortion', type=float, nargs='+', default=None, metavar='D',
                   help='the lens coefficients in CameraInfo order: plumb_bob K1 K2 P1 P2 K3, '
                   'rational_polynomial K1 K2 P1 P2 K3 K4 K5 K6, equidistant K1 K2 K3 K4 '
                   '(default all zero)')
    p.add_argument('--camera-offset', type=float, nargs=3, default=d.camera_offset_m,
                   metavar=('X', 'Y', 'Z'),
                   help='camera centre in the UAV body frame (FLU, m; default 0.08 0 -0.04)')
    p.add_argument('--attitude-wander-deg', type=float, default=d.attitude_jitter_deg,
                   metavar='DEG', help='std of the airframe roll and pitch wander (degrees, '
                   'default 0.4; heading wanders half as much)')
    p.add_argument('--ugv-size', type=float, nargs=3, default=d.ugv_size,
                   metavar=('L', 'W', 'H'), help='UGV cuboid (m)')
    p.add_argument('--range', type=float, nargs=2, default=d.range_m, metavar=('MIN', 'MAX'),
                   help='UGV waypoint distance from the UAV (m)')
    p.add_argument('--pixel-noise', type=float, default=d.pixel_noise_px,
                   help='std of each box edge (px)')
    p.add_argument('--miss-rate', type=float, default=d.miss_rate)
    p.add_argument('--pose-noise-mm', type=float, default=d.pose_noise_mm)
    p.add_argument('--latency-ms', type=float, nargs=2, default=d.latency_ms,
                   metavar=('MIN', 'MAX'), help='detector latency: capture -> bag receive')
    p.add_argument('--camera-clock-offset-ms', type=float, default=d.camera_clock_offset_ms,
                   help='add a camera-vs-VICON clock offset to detection stamps (default 0: '
                   'labels exact)')
    p.add_argument('--distractors', action=argparse.BooleanOptionalAction,
                   default=d.distractors,
                   help="a walking person (class 'person') sometimes in view")
    p.add_argument('--false-positive-rate', type=float, default=d.false_positive_rate,
                   help="per-frame probability of a low-score (< 0.35) 'ugv' false positive")


def _register_simulate(subparsers):
    """Add `fuzzy-yaw simulate`."""
    d = SimConfig()
    p = subparsers.add_parser(
        'simulate', help='write a simulated arena recording (rosbag2: MCAP or sqlite3)',
        description='Write a seeded, deterministic rosbag2 recording of a hovering UAV whose '
        'pitched-down camera watches a UGV: VICON poses at 100 Hz, Detection2DArray at 30 Hz, '
        'CameraInfo. World frame z-up (REP-103); bearings positive = target to the right.')
    p.add_argument('--out', required=True, metavar='DIR', help='bag directory to create')
    p.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    p.add_argument('--compression', choices=('auto', 'none', 'storage', 'message', 'file'),
                   default='auto', help='zstd: storage = MCAP chunks (auto for mcap), message '
                   'or file (rosbag2 modes); auto = none for sqlite3')
    p.add_argument('--force', action='store_true', help='replace a non-empty --out')
    add_scene_arguments(p, d)
    p.add_argument('--uav-heading-drift-deg-s', type=float, default=d.uav_heading_drift_deg_s)
    p.add_argument('--pose-type', choices=('pose', 'transform'), default=d.pose_type,
                   help='geometry_msgs PoseStamped or TransformStamped (vicon_bridge style)')
    p.add_argument('--no-empty-frames', action='store_true',
                   help='skip Detection2DArray messages of frames without detections')
    p.add_argument('--roi', action='store_true',
                   help='also write the UGV box as sensor_msgs/RegionOfInterest')
    p.add_argument('--roi-only', action='store_true',
                   help='write RegionOfInterest instead of Detection2DArray')
    p.add_argument('--camera-info-every', type=int, default=d.camera_info_every, metavar='N',
                   help='CameraInfo with every N-th frame (0 = none)')
    p.add_argument('--detections-topic', default=d.topics['detections'])
    p.add_argument('--roi-topic', default=d.topics['roi'])
    p.add_argument('--camera-info-topic', default=d.topics['camera_info'])
    p.add_argument('--uav-pose-topic', default=d.topics['uav_pose'])
    p.add_argument('--ugv-pose-topic', default=d.topics['ugv_pose'])
    p.add_argument('--tf-static', nargs='?', const='/tf_static', default='/tf_static',
                   metavar='TOPIC',
                   help='record the camera mount (base_link <- camera_link <- '
                   'camera_optical_frame, pitch and yaw offset as set) as a latched '
                   'tf2_msgs/TFMessage on TOPIC (default: on, /tf_static), from which extract '
                   'takes the pitch')
    p.add_argument('--no-tf-static', dest='tf_static', action='store_const', const=None,
                   help='record no camera mount (a bag without /tf_static)')
    p.add_argument('--truth-csv', metavar='FILE',
                   help='also write each UGV detection with its noise-free bearing')
    p.set_defaults(func=cmd_simulate)
