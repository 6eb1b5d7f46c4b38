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
yaw_node end-to-end latency, sustained rate and memory over loopback DDS.

The node runs in a child process (the real executable path:
`python -m fuzzy_yaw_ros.ros.yaw_node`, RegionOfInterest input, reliable QoS);
this process publishes boxes and receives the yaws.

  1. latency at 30 Hz: publish -> yaw received, p50 / p99 / max;
  2. sustained rate: steps of increasing input rate, each checked for loss
     (every box must come back as a yaw); the highest loss-free step;
  3. the node's RSS (VmRSS of the child) sampled once a second over the run.

    .venv/bin/python bench/node_latency.py              # about 20 s + rate steps
    .venv/bin/python bench/node_latency.py --long       # 10-minute 30 Hz run
    .venv/bin/python bench/node_latency.py --camera     # the camera model (CameraInfo K/D)
    .venv/bin/python bench/node_latency.py --pipeline   # per-message cost, paper vs camera,
                                                        # prediction off vs on
    .venv/bin/python bench/node_latency.py --pipeline --pairs 31 --pairs-only
                                                        # only the targets' pass pairs

--camera serves params/sugeno_camera.json and publishes a calibrated CameraInfo (the
sample's camera, --distortion for a lens). --pipeline times the node's per-message work
(live.LivePipeline.frame, in this process, no DDS) for the paper model and the camera model
on a pinhole and on a distorted lens, each with `prediction` off and on (on: one gyro sample
per frame fed too, the frame answered 40 ms after its capture stamp); then, for the targets
(prediction on within 1.5x of off, camera with attitude within 2x of paper), --pairs
interleaved pass pairs: the median of the pairs' CPU ratios and how many pairs meet it.

Network safety: forces ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and uses
ROS_DOMAIN_ID from the environment (or 1 + pid % 101: ROS 2's safe range is 0-101).
"""

import argparse
import collections
import contextlib
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 101))

import numpy as np  # noqa: E402

W, H = 640, 480
SHIPPED_MODEL = Path(__file__).resolve().parents[1] / 'params' / 'sugeno.json'
CAMERA_MODEL = SHIPPED_MODEL.with_name('sugeno_camera.json')
SAMPLE_K = (554.2562584220408, 0.0, 320.0, 0.0, 554.2562584220408, 240.0, 0.0, 0.0, 1.0)
LENS_D = (-0.25, 0.06, 0.0005, -0.0005, 0.0)


def rss_kib(pid):
    with open(f'/proc/{pid}/status') as handle:
        for line in handle:
            if line.startswith('VmRSS:'):
                return int(line.split()[1])
    return -1


class Bench:
    def __init__(self, ctx):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import RegionOfInterest
        from std_msgs.msg import Float64
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.node = rclpy.create_node('yaw_bench', context=ctx)
        from sensor_msgs.msg import CameraInfo
        self.pub = self.node.create_publisher(RegionOfInterest, 'detections/roi', qos)
        self.info_pub = self.node.create_publisher(CameraInfo, 'camera/camera_info', qos)
        self.sub = self.node.create_subscription(Float64, 'yaw_correction', self._on_yaw, qos)
        self.executor = SingleThreadedExecutor(context=ctx)
        self.executor.add_node(self.node)
        self.roi = RegionOfInterest(x_offset=300, y_offset=200, width=60, height=60)
        self.sent = collections.deque()
        self.latencies = []
        self.received = 0

    def _on_yaw(self, msg):
        now = time.perf_counter_ns()
        self.received += 1
        if self.sent:
            self.latencies.append(now - self.sent.popleft())

    def publish(self):
        self.sent.append(time.perf_counter_ns())
        self.pub.publish(self.roi)

    def spin_until(self, condition, timeout):
        deadline = time.monotonic() + timeout
        while not condition() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.001)
        return condition()

    def drain(self, quiet=1.0):
        last, t = -1, time.monotonic()
        while time.monotonic() - t < quiet:
            self.executor.spin_once(timeout_sec=0.01)
            if self.received != last:
                last, t = self.received, time.monotonic()


def run_rate(bench, rate, seconds, rss, pid):
    """Publish at `rate` Hz for `seconds`; return (published, received, achieved Hz)."""
    bench.sent.clear()
    bench.latencies.clear()
    start_received = bench.received
    period = 1.0 / rate
    t0 = time.perf_counter()
    n = 0
    next_rss = time.monotonic() + 1.0
    while True:
        now = time.perf_counter()
        if now - t0 >= seconds:
            break
        due = int((now - t0) / period) + 1
        while n < due:
            bench.publish()
            n += 1
        bench.executor.spin_once(timeout_sec=0 if rate > 200 else min(period / 4, 0.002))
        if time.monotonic() >= next_rss:
            rss.append(rss_kib(pid))
            next_rss += 1.0
    achieved = n / (time.perf_counter() - t0)
    bench.drain()
    return n, bench.received - start_received, achieved


def pct(values, q):
    return float(np.percentile(np.asarray(values) / 1e6, q))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=20.0, help='30 Hz phase length')
    parser.add_argument('--long', action='store_true', help='30 Hz phase of 600 s')
    parser.add_argument('--rates', type=float, nargs='+',
                        default=[500, 1000, 2000, 3000, 4000, 6000])
    parser.add_argument('--step-seconds', type=float, default=3.0)
    parser.add_argument('--model', default=str(SHIPPED_MODEL),
                        help='model file (default: the shipped params/sugeno.json)')
    parser.add_argument('--no-floor', action='store_true',
                        help='skip the trivial echo node measured first as the floor')
    parser.add_argument('--camera', action='store_true',
                        help='serve the camera model and publish a calibrated CameraInfo')
    parser.add_argument('--distortion', action='store_true',
                        help=f'with --camera: the CameraInfo has lens distortion D={LENS_D}')
    parser.add_argument('--pipeline', action='store_true',
                        help='only the in-process per-message cost, paper vs camera mode')
    parser.add_argument('--pairs', type=int, default=21, metavar='N',
                        help='with --pipeline: interleaved pass pairs (2,000 frames each), '
                        'prediction off / on for the 1.5x target and paper / '
                        'camera-with-attitude for the 2x target; 0 skips them')
    parser.add_argument('--frames', type=int, default=20000,
                        help='with --pipeline: frames per pass of the table')
    parser.add_argument('--pairs-only', action='store_true',
                        help='with --pipeline: only the interleaved pairs, not the table')
    args = parser.parse_args(argv)
    seconds = 600.0 if args.long else args.seconds
    if args.pipeline:
        return pipeline_costs(args.frames, pairs=args.pairs, table=not args.pairs_only)
    if args.camera and args.model == str(SHIPPED_MODEL):
        args.model = str(CAMERA_MODEL)

    import rclpy
    node_cmd = node_command(args.model)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=[])
    try:
        bench = Bench(ctx)
        if not args.no_floor:
            echo = [sys.executable, str(Path(__file__).with_name('echo_node.py'))]
            with started(echo) as floor_child:
                connect(bench)
                n, got, _ = run_rate(bench, 30.0, min(seconds, 20.0), [], floor_child.pid)
                lat = list(bench.latencies)
                print(f'floor (trivial rclpy echo node) at 30 Hz: sent {n}, received {got}; '
                      f'p50 {pct(lat, 50):.3f} ms, p99 {pct(lat, 99):.3f} ms, '
                      f'max {pct(lat, 100):.3f} ms')
        with started(node_cmd) as child:
            if args.camera:
                send_camera_info(bench, LENS_D if args.distortion else (0.0,) * 5)
            connect(bench)
            report_node(bench, child, seconds, args)
    finally:
        ctx.try_shutdown()


def send_camera_info(bench, d):
    """Publish the calibrated CameraInfo the camera model needs (once matched)."""
    from sensor_msgs.msg import CameraInfo
    if not bench.spin_until(lambda: bench.info_pub.get_subscription_count() > 0, 30):
        sys.exit('node did not match the CameraInfo within 30 s')
    bench.info_pub.publish(CameraInfo(width=W, height=H, k=list(SAMPLE_K), d=list(d),
                                      distortion_model='plumb_bob'))


CASES = (('paper', SHIPPED_MODEL, None), ('camera, pinhole', CAMERA_MODEL, (0.0,) * 5),
         ('camera, distorted lens', CAMERA_MODEL, LENS_D))


def pipeline_costs(frames=20000, repeats=5, pairs=21, table=True):
    """
    Per-message cost of LivePipeline.frame: paper vs camera model, prediction, attitude (us).

    The table: two measures of each, the median wall time per message over `repeats`
    passes, and the thread's CPU time per message, the least over the passes (what the work
    itself costs: on a shared machine the wall time also counts the time other processes held
    the core). Then `pairs` interleaved pass pairs for each target (prediction_pairs,
    attitude_pairs): the targets' measure, steadier than separate passes.
    """
    from fuzzy_yaw_ros.live import candidates_from_roi
    rng = np.random.default_rng(0)
    x = rng.uniform(20, 560, frames)
    y = rng.uniform(150, 380, frames)
    cands = [candidates_from_roi(int(a), int(b), 60, 45, 'ugv') for a, b in zip(x, y)]
    results = _table(cands, repeats) if table else {}
    if pairs:
        prediction_pairs(cands[:2000], pairs)
        attitude_pairs(cands[:2000], pairs)
    return results


def _table(cands, repeats):
    """Time the table of pipeline_costs: each case's passes one after another."""
    from fuzzy_yaw_ros.core import load_model
    frames, cases = len(cands), CASES
    results, cpu = {}, {}
    print(f'load average {os.getloadavg()[0]:.2f} at the start')
    for name, path, d in cases:
        for prediction in (False, True):
            key = name + (', prediction' if prediction else '')
            results[key], cpu[key] = _frame_cost(load_model(path), d, cands, repeats,
                                                 prediction)
            print(f'{key:36s} {results[key]:7.2f} us per message wall (median of {repeats} x '
                  f'{frames} frames), {cpu[key]:6.2f} us CPU (least)')
    base = results['paper']
    for name in list(results)[1:]:
        print(f'{name}: {results[name] / base:.2f}x the paper mode')
    for name, _, _ in cases:
        on = name + ', prediction'
        print(f'{name}: prediction on {results[on] / results[name]:.2f}x off wall, '
              f'{cpu[on] / cpu[name]:.2f}x CPU (target <= 1.5x)')
    key = 'camera, distorted lens, attitude'       # attitude_source imu: roll and pitch
    results[key], cpu[key] = _frame_cost(load_model(CAMERA_MODEL), LENS_D, cands, repeats,
                                         False, True)
    print(f'{key:36s} {results[key]:7.2f} us per message wall, {cpu[key]:6.2f} us CPU: '
          f'{results[key] / base:.2f}x the paper mode wall, {cpu[key] / cpu["paper"]:.2f}x CPU '
          '(target <= 2x)')
    print(f'load average {os.getloadavg()[0]:.2f} at the end')
    return results


def _frame_cost(model, d, cands, repeats, prediction, attitude=False):
    """(median wall us, least thread-CPU us) per frame of LivePipeline.frame over the passes."""
    run = _case(model, d, prediction, attitude)
    runs, cpu = zip(*(run(cands, r) for r in range(repeats)))
    return float(np.median(runs)), min(cpu)


def _case(model, d, prediction=False, attitude=False, own=None):
    """
    Return run(cands, r) -> (wall us, thread-CPU us) per frame of one pass of LivePipeline.frame.

    attitude: an Imu orientation (roll 2 deg, pitch 4 deg) taken before every frame.
    own=True: the camera counted as the model's own, so that the camera Sugeno adds its
    residual (on a lens it was not fitted on it gives the geometric bearing alone).
    """
    from fuzzy_yaw_ros.live import default_settings, LivePipeline
    clock = [0]
    pipe = LivePipeline(model, default_settings(prediction=prediction,
                                                attitude_source='imu' if attitude else 'none'),
                        now_ns=lambda: clock[0] + 40_000_000)
    pipe.camera_info(W, H, SAMPLE_K if d is not None else None, d or (), 'plumb_bob')
    if own is not None:
        pipe._own = own
    gyro = pipe.predictor.gyro if prediction else None
    passes = [0]

    def run(cands, r):
        start = pipe.counters.published
        passes[0] += 1
        t0, c0 = time.perf_counter(), time.thread_time()
        for i, c in enumerate(cands):
            stamp = (1 + passes[0] * 1000) * 1_000_000_000 + i * 33_000_000
            clock[0] = stamp
            if gyro is not None:
                gyro('imu', stamp + 30_000_000, 0.3)
            if attitude:    # roll 2 deg, pitch 4 deg, an Imu orientation per frame
                pipe.attitude.take(stamp, 0.017442, 0.034894, -0.000609, 0.999239)
            pipe.frame(c, stamp)
        cpu = (time.thread_time() - c0) / len(cands) * 1e6
        wall = (time.perf_counter() - t0) / len(cands) * 1e6
        assert pipe.counters.published - start == len(cands), pipe.counters.no_output
        return wall, cpu
    return run


def interleaved(first, second, cands, pairs):
    """
    Return (CPU ratios, wall ratios) of second over first, one per pair of passes.

    Each pair is one pass of each, in alternating order (ABBA), so that a slower or faster
    stretch of a shared machine weighs on both. first, second: run(cands, r) -> (wall us,
    thread-CPU us) per frame (_case); one pass of each first, not counted (warm).
    """
    first(cands, 0), second(cands, 0)
    cpu, wall = [], []
    for k in range(pairs):
        order = (first, second) if k % 2 == 0 else (second, first)
        (w0, c0), (w1, c1) = (run(cands, k) for run in order)
        if k % 2:
            (w0, c0), (w1, c1) = (w1, c1), (w0, c0)
        cpu.append(c1 / c0)
        wall.append(w1 / w0)
    return cpu, wall


def _pairs_line(name, cpu, wall, target):
    """One case's line: the median pair ratio, least-most, how many pairs meet the target."""
    return (f'  {name}: CPU {np.median(cpu):.2f}x (pairs {min(cpu):.2f}-{max(cpu):.2f}), '
            f'wall {np.median(wall):.2f}x ({min(wall):.2f}-{max(wall):.2f}); '
            f'{sum(r <= target for r in cpu)} of {len(cpu)} pairs <= {target:g}x CPU '
            f'(target <= {target:g}x)')


def prediction_pairs(cands, pairs=21):
    """
    Compare prediction on to off pass by pass, for each mode of the table (the <= 1.5x target).

    interleaved() pairs: the median, least and most of the pairs' CPU (and wall) ratios and
    how many pairs are within 1.5x. On: one gyro sample per frame too, as in the table.
    """
    from fuzzy_yaw_ros.core import load_model
    print(f'prediction on against off: {pairs} interleaved pairs of {len(cands)} frames each, '
          f'load average {os.getloadavg()[0]:.2f} at the start')
    out = {}
    for name, path, d in CASES:
        cpu, wall = interleaved(_case(load_model(path), d), _case(load_model(path), d, True),
                                cands, pairs)
        out[name] = float(np.median(cpu))
        print(_pairs_line(name, cpu, wall, 1.5))
    print(f'  load average {os.getloadavg()[0]:.2f} at the end')
    return out


def attitude_pairs(cands, pairs=21):
    """
    Compare the camera mode with attitude to the paper mode pass by pass (the <= 2x target).

    interleaved() pairs: the median, least and most of the pairs' thread CPU (and wall)
    ratios and how many are within 2x. Three camera cases:
    the distorted lens as the model's own camera (undistortion and the residual: the
    costliest), as a foreign one (the geometric bearing alone), and the shipped camera
    model on its own pinhole camera.
    """
    from fuzzy_yaw_ros.core import load_model
    paper = _case(load_model(SHIPPED_MODEL), None)
    cases = {'lens as its own camera (residual on)': _case(load_model(CAMERA_MODEL), LENS_D,
                                                           False, True, own=True),
             'lens as a foreign camera': _case(load_model(CAMERA_MODEL), LENS_D, False, True),
             "pinhole, the model's own": _case(load_model(CAMERA_MODEL), (0.0,) * 5, False,
                                               True)}
    print(f'camera, distorted lens, attitude against paper: {pairs} interleaved pairs of '
          f'{len(cands)} frames each, load average {os.getloadavg()[0]:.2f} at the start')
    out = {}
    for name, camera in cases.items():
        cpu, wall = interleaved(paper, camera, cands, pairs)
        out[name] = float(np.median(cpu))
        print(_pairs_line(name, cpu, wall, 2.0))
    print(f'  load average {os.getloadavg()[0]:.2f} at the end')
    return out


def node_command(model, executor=None):
    """
    Return the real yaw_node executable.

    RegionOfInterest input, reliable QoS, a fixed image size; executor: the
    node's `executor` parameter (None: its default).
    """
    extra = ['-p', f'executor:={executor}'] if executor else []
    return [sys.executable, '-m', 'fuzzy_yaw_ros.ros.yaw_node', '--ros-args',
            '-p', f'model_path:={model}', '-p', 'detection_type:=roi',
            '-p', 'input_qos:=reliable', '-p', f'image_width:={W}',
            '-p', f'image_height:={H}', *extra, '--log-level', 'warn']


@contextlib.contextmanager
def started(cmd):
    """Return a child process in its own process group, stopped with SIGINT."""
    child = subprocess.Popen(cmd, env=dict(os.environ), start_new_session=True)
    try:
        yield child
    finally:
        if child.poll() is None:
            os.killpg(child.pid, signal.SIGINT)
        child.wait(timeout=20)


def connect(bench):
    """Wait for the DDS match, then until answers flow."""
    if not bench.spin_until(lambda: bench.pub.get_subscription_count() > 0
                            and bench.sub.get_publisher_count() > 0, 30):
        sys.exit('node did not match within 30 s')
    # warm-up: until answers flow (the first messages after a match can be slow)
    bench.received = 0
    bench.spin_until(lambda: (bench.publish() or True) and bench.received > 5, 10)
    bench.drain(0.5)


def report_node(bench, child, seconds, args):
    """yaw_node: 30 Hz latency, then rate steps until loss, and its RSS."""
    print(f'domain {os.environ["ROS_DOMAIN_ID"]}, node pid {child.pid}, model {args.model}')
    rss = [rss_kib(child.pid)]
    n, got, achieved = run_rate(bench, 30.0, seconds, rss, child.pid)
    lat = list(bench.latencies)
    print(f'30 Hz for {seconds:.0f} s: sent {n}, received {got}; latency publish->yaw '
          f'p50 {pct(lat, 50):.3f} ms, p99 {pct(lat, 99):.3f} ms, max {pct(lat, 100):.3f} ms')
    best = 0.0
    for rate in args.rates:
        n, got, achieved = run_rate(bench, rate, args.step_seconds, rss, child.pid)
        lat = list(bench.latencies)
        lossless = got == n
        print(f'{rate:7.0f} Hz target: achieved {achieved:7.0f}/s, sent {n}, received {got}'
              f'{"" if lossless else " (LOSS)"}; latency p50 {pct(lat, 50):.3f} ms '
              f'p99 {pct(lat, 99):.3f} ms')
        if lossless and achieved >= 0.95 * rate:
            best = max(best, achieved)
        else:
            break
    print(f'highest sustained input rate with no loss: {best:.0f} detections/s')
    rss.append(rss_kib(child.pid))
    print(f'node RSS: start {rss[0] / 1024:.1f} MiB, end {rss[-1] / 1024:.1f} MiB, '
          f'max {max(rss) / 1024:.1f} MiB over {len(rss)} samples')


if __name__ == '__main__':
    main()
