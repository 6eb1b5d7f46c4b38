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

r"""
yaw_node soak: a steady input rate for minutes, measured window by window.

The node runs as a child process exactly as bench/node_latency.py starts it
(`python -m fuzzy_yaw_ros.ros.yaw_node`, RegionOfInterest input, reliable
QoS, the shipped params/sugeno.json); this process publishes one box every
1/--rate s, scheduled by the clock (message k is due at t0 + k/rate, so a
late loop catches up instead of shifting the schedule), and receives the yaws.

Per --window: sent, received, latency publish -> yaw p50/p99/max, the node's
RSS (VmRSS) and CPU% (utime + stime from /proc/<pid>/stat), this process's
CPU% and how far publishing fell behind the schedule. A loss is declared only
after a final drain. The node's own counters (diagnostics on /diagnostics:
messages_in, accepted, no_output.*, rejected_box.*) are read before and
after, to show the drops inside the node.

    FUZZY_YAW_DOMAIN_ID=42 source scripts/ros_env.sh && \\
        isolated .venv/bin/python bench/soak.py [--rate 1000] [--minutes 10] [--window 10]

stdout: a table per window, a summary, and the whole run as one JSON object
on the last line. --json PATH also writes that JSON; --figure PATH (default
docs/img/fig_soak.png) the 3-panel figure (rates, latency, RSS vs time).

Network safety: forces ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and uses
ROS_DOMAIN_ID from the environment (or 1 + pid % 101: ROS 2's safe range is 0-101).
"""

import argparse
import json
import os
from pathlib import Path
import signal
import statistics
import subprocess
import sys
import threading
import time

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 101))

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from bench.node_latency import (Bench, connect, node_command, rss_kib, SHIPPED_MODEL,  # noqa: E402
                                started)
from fuzzy_yaw_ros.atomic import atomic_open, atomic_write_text  # noqa: E402
from fuzzy_yaw_ros.live.settings import EXECUTOR_CHOICES  # noqa: E402
import numpy as np  # noqa: E402

CLOCK_TICKS = os.sysconf('SC_CLK_TCK')
DIAG_WAIT_S = 5.0       # the node publishes diagnostics at 1 Hz
DRAIN_QUIET_S = 2.0     # no answer for this long ends the final drain


def cpu_seconds(pid):
    """Return utime + stime of a process, seconds (fields 14 and 15 of /proc/<pid>/stat)."""
    with open(f'/proc/{pid}/stat') as handle:
        fields = handle.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS


class Diagnostics:
    """The newest key/value set the node published on /diagnostics."""

    def __init__(self, bench):
        from diagnostic_msgs.msg import DiagnosticArray
        self.values, self.count = None, 0
        self.fqn = '/yaw_node'
        bench.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 10)

    def _on_diag(self, msg):
        for status in msg.status:
            if status.hardware_id == self.fqn:
                self.values = {kv.key: kv.value for kv in status.values}
                self.count += 1

    def fresh(self, bench):
        """Wait for the next message; its values (None if none came)."""
        seen = self.count
        bench.spin_until(lambda: self.count > seen, DIAG_WAIT_S)
        return self.values if self.count > seen else None


def node_counters(values):
    """Return the node's cumulative counters: inputs, accepted and every kind of drop."""
    keys = ('messages_in', 'accepted')
    counters = {k: int(values[k]) for k in keys if k in values}
    counters.update({k: int(v) for k, v in values.items()
                     if k.startswith(('no_output.', 'rejected_box.'))})
    return counters


def ms(latencies_ns, q):
    return float(np.percentile(latencies_ns, q) / 1e6) if len(latencies_ns) else float('nan')


class Window:
    """Counters at the start of one measuring window."""

    def __init__(self, bench, pid, sent, start):
        self.start, self.sent = start, sent
        self.received = bench.received
        self.node_cpu = cpu_seconds(pid)
        self.own_cpu = time.process_time()
        self.max_lag = 0.0

    def close(self, bench, pid, sent, end):
        """Return this window's row; resets the bench's latency list."""
        latencies, bench.latencies = np.asarray(bench.latencies, dtype=np.int64), []
        seconds = end - self.start
        row = {
            't_end_s': end, 'seconds': seconds,
            'sent': sent - self.sent, 'received': bench.received - self.received,
            'p50_ms': ms(latencies, 50), 'p99_ms': ms(latencies, 99),
            'max_ms': ms(latencies, 100),
            'node_rss_kib': rss_kib(pid),
            'node_cpu_pct': 100.0 * (cpu_seconds(pid) - self.node_cpu) / seconds,
            'bench_cpu_pct': 100.0 * (time.process_time() - self.own_cpu) / seconds,
            'max_schedule_lag_ms': 1e3 * self.max_lag,
        }
        row['sent_rate'] = row['sent'] / seconds
        row['received_rate'] = row['received'] / seconds
        return row, latencies


def soak(bench, pid, rate, seconds, window_s, on_window):
    """
    Publish at `rate` for `seconds`.

    (sent, a row per window, answers received in the final drain, every latency in ns).
    """
    bench.sent.clear()
    bench.latencies = []
    rows, all_latencies = [], []
    total = int(round(rate * seconds))
    n = 0
    t0 = time.perf_counter()
    current = Window(bench, pid, n, 0.0)
    boundary = window_s
    while n < total:
        now = time.perf_counter() - t0
        if now >= boundary and boundary < seconds - 0.5 * window_s:  # the last: after the loop
            row, latencies = current.close(bench, pid, n, now)
            rows.append(row)
            all_latencies.append(latencies)
            on_window(row)
            current = Window(bench, pid, n, now)
            boundary += window_s
        due = min(total, int(now * rate) + 1)
        if due > n:
            current.max_lag = max(current.max_lag, now - n / rate)
        while n < due:
            bench.publish()
            n += 1
        wake = min(n / rate, boundary)
        bench.executor.spin_once(timeout_sec=max(0.0, wake - (time.perf_counter() - t0)))
    row, latencies = current.close(bench, pid, n, time.perf_counter() - t0)
    rows.append(row)
    all_latencies.append(latencies)
    on_window(row)
    # The answers still in flight at the last publication arrive in the drain.
    before_drain = bench.received
    bench.drain(DRAIN_QUIET_S)
    all_latencies.append(np.asarray(bench.latencies, dtype=np.int64))
    return n, rows, bench.received - before_drain, np.concatenate(all_latencies)


HEADER = (f'{"t (s)":>7} {"sent":>7} {"recv":>7} {"sent/s":>7} {"recv/s":>7} '
          f'{"p50 ms":>7} {"p99 ms":>7} {"max ms":>7} {"RSS MiB":>8} {"node %":>7} '
          f'{"bench %":>7} {"lag ms":>7}')


def format_row(row):
    return (f'{row["t_end_s"]:7.1f} {row["sent"]:7d} {row["received"]:7d} '
            f'{row["sent_rate"]:7.0f} {row["received_rate"]:7.0f} {row["p50_ms"]:7.3f} '
            f'{row["p99_ms"]:7.3f} {row["max_ms"]:7.2f} {row["node_rss_kib"] / 1024:8.1f} '
            f'{row["node_cpu_pct"]:7.1f} {row["bench_cpu_pct"]:7.1f} '
            f'{row["max_schedule_lag_ms"]:7.2f}')


def summarize(sent, rows, drained, latencies, rss_start_kib, node_before, node_after):
    received = sum(r['received'] for r in rows) + drained
    p99s = [r['p99_ms'] for r in rows]
    # Growth after a warm-up window: from the end of the first window to the end.
    rss_warm, rss_end = rows[0]['node_rss_kib'], rows[-1]['node_rss_kib']
    summary = {
        'sent': sent, 'received': received, 'received_in_drain': drained,
        'lost': sent - received,
        'latency_p50_ms': ms(latencies, 50), 'latency_p99_ms': ms(latencies, 99),
        'latency_max_ms': ms(latencies, 100),
        'window_p99_ms_min': min(p99s), 'window_p99_ms_median': statistics.median(p99s),
        'window_p99_ms_max': max(p99s),
        'node_rss_start_mib': rss_start_kib / 1024,
        'node_rss_after_first_window_mib': rss_warm / 1024,
        'node_rss_end_mib': rss_end / 1024,
        'node_rss_growth_mib': (rss_end - rss_warm) / 1024,
        'node_cpu_pct_mean': statistics.fmean(r['node_cpu_pct'] for r in rows),
        'max_schedule_lag_ms': max(r['max_schedule_lag_ms'] for r in rows),
    }
    if node_before and node_after:
        delta = {k: v - node_before.get(k, 0) for k, v in node_after.items()}
        summary['node_counters'] = delta
        summary['node_drops'] = sum(v for k, v in delta.items()
                                    if k.startswith(('no_output.', 'rejected_box.')))
    return summary


def print_summary(s, rate, minutes):
    print(f'\n{minutes:g} min at {rate:g}/s: sent {s["sent"]}, received {s["received"]}, '
          f'({s["received_in_drain"]} of them in the final drain), lost {s["lost"]} '
          f'(counted after the drain: {DRAIN_QUIET_S:g} s without an answer)')
    print(f'latency publish->yaw over the run: p50 {s["latency_p50_ms"]:.3f} ms, '
          f'p99 {s["latency_p99_ms"]:.3f} ms, max {s["latency_max_ms"]:.2f} ms; '
          f'window p99 min/median/max {s["window_p99_ms_min"]:.3f}/'
          f'{s["window_p99_ms_median"]:.3f}/{s["window_p99_ms_max"]:.3f} ms')
    print(f'node RSS: start {s["node_rss_start_mib"]:.1f} MiB, after the first window '
          f'{s["node_rss_after_first_window_mib"]:.1f} MiB, end {s["node_rss_end_mib"]:.1f} MiB, '
          f'growth {s["node_rss_growth_mib"]:+.2f} MiB; node CPU mean '
          f'{s["node_cpu_pct_mean"]:.0f}%; publishing at most {s["max_schedule_lag_ms"]:.2f} ms '
          f'behind schedule')
    if 'node_counters' in s:
        c = s['node_counters']
        print(f'node counters over the soak: messages_in {c.get("messages_in")} of '
              f'{s["sent"]} sent, accepted {c.get("accepted")}, drops inside the node '
              f'{s["node_drops"]}')
    else:
        print('node counters: no diagnostics received')


def rounded(value):
    """Floats to 6 significant digits for the JSON, as bench/inference.py."""
    if isinstance(value, float):
        return float(f'{value:.6g}')
    if isinstance(value, dict):
        return {k: rounded(v) for k, v in value.items()}
    if isinstance(value, list):
        return [rounded(v) for v in value]
    return value


def write_figure(path, rows, result):
    import matplotlib
    matplotlib.use('Agg', force=True)
    import matplotlib.pyplot as plt
    t = [r['t_end_s'] - r['seconds'] / 2 for r in rows]
    fig, (ax_rate, ax_lat, ax_rss) = plt.subplots(3, 1, figsize=(7.0, 7.5), dpi=110, sharex=True)
    ax_rate.plot(t, [r['sent_rate'] for r in rows], 'o-', label='sent')
    ax_rate.plot(t, [r['received_rate'] for r in rows], 's--', label='received')
    ax_rate.set_ylabel('messages/s')
    ax_rate.legend(fontsize=8)
    ax_lat.plot(t, [r['p50_ms'] for r in rows], 'o-', label='p50')
    ax_lat.plot(t, [r['p99_ms'] for r in rows], 's-', label='p99')
    ax_lat.set_ylabel('publish -> yaw (ms)')
    ax_lat.legend(fontsize=8)
    ax_rss.plot(t, [r['node_rss_kib'] / 1024 for r in rows], 'o-')
    ax_rss.set_ylabel('node RSS (MiB)')
    ax_rss.set_xlabel(f'time (s), one point per {result["window_s"]:g} s window')
    s = result['summary']
    ax_rate.set_title(f'yaw_node soak: {result["rate"]:g}/s for {result["minutes"]:g} min, '
                      f'sent {s["sent"]}, lost {s["lost"]}, RSS growth '
                      f'{s["node_rss_growth_mib"]:+.2f} MiB', fontsize=9)
    ax_lat.set_yscale('log')
    for ax in (ax_rate, ax_rss):   # from zero: a flat line must look flat
        ax.set_ylim(0.0, 1.15 * max(line.get_ydata().max() for line in ax.get_lines()))
    for ax in (ax_rate, ax_lat, ax_rss):
        ax.grid(alpha=0.3, which='both')
    fig.tight_layout()
    with atomic_open(path, 'wb') as handle:
        fig.savefig(handle, format='png')
    plt.close(fig)


def soak_echo(args):
    """Soak the trivial echo node as the node is soaked; return its summary."""
    import rclpy
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=[])
    cmd = [sys.executable, str(REPO / 'bench' / 'echo_node.py'),
           '--executor', args.executor or EXECUTOR_CHOICES[0]]
    try:
        bench = Bench(ctx)
        with started(cmd) as child:
            connect(bench)
            rss_start = rss_kib(child.pid)
            sent, rows, drained, latencies = soak(bench, child.pid, args.rate,
                                                  args.minutes * 60.0, args.window,
                                                  lambda r: None)
    finally:
        ctx.try_shutdown()
    return summarize(sent, rows, drained, latencies, rss_start, None, None)


class StampedSubscriber:
    """bench/stamped_subscriber.py in its own process, its stdout lines read by a thread."""

    def __init__(self):
        self.child = subprocess.Popen(
            [sys.executable, str(REPO / 'bench' / 'stamped_subscriber.py')],
            stdout=subprocess.PIPE, text=True)
        self.lines = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        if not self.wait_for('ready', 60):
            self.child.kill()
            sys.exit('the stamped subscriber did not start within 60 s')

    def _read(self):
        for line in self.child.stdout:
            self.lines.append(line.strip())

    def wait_for(self, line, timeout, spin=None):
        """Wait until the subscriber has printed `line` (spin(): between looks); True if so."""
        deadline = time.monotonic() + timeout
        while line not in self.lines and time.monotonic() < deadline:
            spin() if spin is not None else time.sleep(0.01)
        return line in self.lines

    def matched(self, bench):
        """
        Publish boxes until the subscriber has a stamped yaw: the node has matched it.

        The node builds and publishes the stamped yaw only while it has a subscriber, so
        a soak started before that match would miss its first second (894 and 929 of
        30,000 in two runs). Then the answers in flight are drained and the count starts
        anew (SIGUSR1; the subscriber says 'counting' once it has).
        """
        def step():
            bench.publish()
            bench.executor.spin_once(timeout_sec=0.002)
        if not self.wait_for('received', 30, step):
            sys.exit('the node published no stamped yaw to the subscriber within 30 s')
        bench.drain(0.5)
        self.child.send_signal(signal.SIGUSR1)
        if not self.wait_for('counting', 10):
            sys.exit('the stamped subscriber did not restart its count within 10 s')

    def result(self):
        """Stop the subscriber; return its JSON line (received, seconds, cpu_pct)."""
        self.child.send_signal(signal.SIGTERM)
        self.child.wait(timeout=30)
        self._reader.join(5)
        return json.loads(self.lines[-1])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--rate', type=float, default=1000.0, help='detections per second')
    parser.add_argument('--minutes', type=float, default=10.0)
    parser.add_argument('--window', type=float, default=10.0, help='seconds per table row')
    parser.add_argument('--model', default=str(SHIPPED_MODEL),
                        help='model file (default: the shipped params/sugeno.json)')
    parser.add_argument('--json', metavar='PATH', help='also write the run as JSON')
    parser.add_argument('--figure', metavar='PATH', default=str(REPO / 'docs/img/fig_soak.png'))
    parser.add_argument('--executor', choices=('drain', 'single'),
                        help="the node's executor parameter (default: the node's default)")
    parser.add_argument('--echo', action='store_true',
                        help='first soak the trivial echo node (bench/echo_node.py) on the '
                        'same executor, the floor, reported beside the node')
    parser.add_argument('--stamped-subscriber', action='store_true',
                        help='a plain subscriber on yaw_correction_stamped in its own process '
                        '(bench/stamped_subscriber.py) through the node soak: its count and CPU')
    args = parser.parse_args(argv)
    echo = soak_echo(args) if args.echo else None
    stamped = StampedSubscriber() if args.stamped_subscriber else None

    import rclpy
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=[])
    try:
        bench = Bench(ctx)
        diagnostics = Diagnostics(bench)
        with started(node_command(args.model, args.executor)) as child:
            connect(bench)
            if stamped is not None:
                stamped.matched(bench)
            node_before = diagnostics.fresh(bench)
            rss_start = rss_kib(child.pid)
            print(f'domain {os.environ["ROS_DOMAIN_ID"]}, node pid {child.pid}, model '
                  f'{args.model}: {args.rate:g}/s for {args.minutes:g} min, '
                  f'{args.window:g} s windows')
            print(HEADER, flush=True)
            sent, rows, drained, latencies = soak(
                bench, child.pid, args.rate, args.minutes * 60.0, args.window,
                lambda r: print(format_row(r), flush=True))
            node_after = diagnostics.fresh(bench)
    finally:
        ctx.try_shutdown()
        stamped = stamped and stamped.result()
    summary = summarize(sent, rows, drained, latencies, rss_start,
                        node_before and node_counters(node_before),
                        node_after and node_counters(node_after))
    print_summary(summary, args.rate, args.minutes)
    if stamped is not None:
        summary['stamped_subscriber'] = stamped
        print(f'yaw_correction_stamped subscriber: received {stamped["received"]} of '
              f'{summary["sent"]} ({summary["sent"] - stamped["received"]} lost), CPU '
              f'{stamped["cpu_pct"]:.1f} % of a core')
    if echo is not None:
        print(f'echo node (the floor, same run, executor {args.executor or "default"}): '
              f'lost {echo["lost"]}, CPU {echo["node_cpu_pct_mean"]:.1f} % of a core, '
              f'p50 {echo["latency_p50_ms"]:.3f} ms, p99 {echo["latency_p99_ms"]:.3f} ms')
    result = {'rate': args.rate, 'minutes': args.minutes, 'window_s': args.window,
              'model': args.model, 'domain_id': os.environ['ROS_DOMAIN_ID'],
              'executor': args.executor or 'default', 'echo_summary': echo,
              'summary': summary, 'windows': rows}
    if args.figure:
        write_figure(args.figure, rows, result)
        print(f'figure -> {args.figure}')
    text = json.dumps(rounded(result))
    if args.json:
        atomic_write_text(args.json, text + '\n')
    print(text)


if __name__ == '__main__':
    main()
