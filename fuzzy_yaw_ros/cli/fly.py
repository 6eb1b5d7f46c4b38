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
`fuzzy-yaw fly`: closed-loop flights of every controller, seeds, report and figures.

Options in, every (seed, controller) pair of eval.flight flown, DIR written whole; the --live
flight comes from cli/fly_live.py. matplotlib and tqdm are imported only when it runs.
"""

from dataclasses import fields, replace
import functools
import json
import math
import os
import time
from typing import Any, Callable

from .argtypes import add_force_argument
from .data import add_scene_arguments, scene_from_args
from .node_params import node_overrides
from ..atomic import atomic_write_text, staged_directory
from ..core import load_model
from ..data.simulator import SimConfig
from ..errors import LiveFlightError, SettingsError
from ..eval import flight_report
from ..eval.extras import require_eval_extra
from ..eval.flight import (config_record, controllers_from, flight_metrics, fly, in_process_node,
                           make_scenario, write_flight_bag)
from ..eval.flight_realism import OPTIONS as REALISM_OPTIONS, realism_from_args
from ..eval.flight_scene import FlightConfig, SCENARIOS, scene_defaults
from ..eval.flight_stats import sweep_results
from ..live import default_model_path, default_settings, FLIGHT_NODE_SETTINGS
from ..outdir import check_out_dir, write_marker
from ..progress import StepBar

DEFAULT_CONTROLLERS = ('oracle', 'oracle_ff', 'ibvs', 'noisy:2', 'pinhole', 'none')
DEFAULT_GAINS = '2.5,4,6,8,12,16'


def register(subparsers: Any, live_flyer: Callable[..., Any] | None = None) -> None:
    """
    Add `fuzzy-yaw fly`.

    `live_flyer(scn, controller, settings, progress, clock=)` flies --live (ros.flight_live's
    fly_live, handed in by cli/fly_live.py; clock: --live-clock); without it --live is refused.
    """
    p = subparsers.add_parser(
        'fly', help='closed-loop flights: does the yaw correction keep the UGV in view?',
        description="Fly the simulated arena in closed loop: the node's yaw correction "
        'turns the UAV (psi_dot = clamp(gain * correction, +-max rate), first-order yaw '
        'response; a node with prediction, and oracle_ff, command the rate themselves, '
        'yaw_rate_command: P at the same gain plus the bearing rate), with the '
        "detector's latency, misses, distractor and false positives and the realism "
        'options below. Every controller flies the same seeded scenario at every gain of '
        '--gains. Writes DIR/results.json, '
        'DIR/report.md and figures. Bearings in degrees, positive = UGV right of the camera '
        'axis.')
    p.add_argument('--out', required=True, metavar='DIR',
                   help='output directory (one an earlier fly wrote is replaced, any other '
                   'is refused: see --force)')
    add_force_argument(p)
    p.add_argument('--model', action='append', default=[], metavar='M.json',
                   help="a model file to fly (repeat for several); default: the node's "
                   'default, the shipped params/sugeno_camera.json')
    p.add_argument('--controllers', default=','.join(DEFAULT_CONTROLLERS),
                   help='comma-separated reference controllers: oracle (the motion-capture '
                   'bearing at capture), oracle_ff (that and the true bearing rate through '
                   "the node's yaw-rate command law: the reference for prediction), ibvs "
                   '((c_x - 0.5) * hfov, no model), noisy:SIGMA (oracle + N(0, SIGMA deg) per '
                   'frame), pinhole (calibrated bearing, no training), none (no yaw control); '
                   f'"" for none of them (default {",".join(DEFAULT_CONTROLLERS)})')
    p.add_argument('--gains', default=DEFAULT_GAINS, metavar='K,...',
                   help='the gain sweep: every controller flies every gain and is reported at '
                   'its best (lowest bearing_rms_all_deg), and at --gain (default '
                   f'{DEFAULT_GAINS})')
    p.add_argument('--seeds', type=int, default=1, metavar='N',
                   help='fly seeds SEED .. SEED+N-1 (default 1)')
    add_scene_arguments(p, scene_defaults())
    _add_loop_arguments(p.add_argument_group('closed loop'))
    _add_realism_arguments(p.add_argument_group(
        'realism (eval.flight_realism; each on by default, 0 turns it off)'))
    n = p.add_argument_group("node (the same settings as yaw_node's parameters)")
    _add_node_and_output_arguments(p, n)
    p.set_defaults(func=functools.partial(cmd_fly, live_flyer=live_flyer))


def _add_loop_arguments(g):
    """Add the closed loop's options (FlightConfig's fields)."""
    d = FlightConfig()
    g.add_argument('--scenario', choices=SCENARIOS, default=d.scenario,
                   help="UGV motion: arena (the simulator's random waypoints), crossing (fast "
                   'across the line of sight), stop_reverse, close_pass, or mixed (legs of '
                   f'the --mix kinds; default {d.scenario})')
    g.add_argument('--gain', type=float, default=d.gain, metavar='K',
                   help='yaw-rate command per radian of correction, 1/s: the fixed gain '
                   f'(results.json fixed_gain; --live and --record fly it; default {d.gain:g})')
    g.add_argument('--max-yaw-rate-deg-s', type=float, default=d.max_yaw_rate_deg_s,
                   help=f'command clamp (default {d.max_yaw_rate_deg_s:g})')
    g.add_argument('--yaw-tau-s', type=float, default=d.yaw_tau_s,
                   help=f'time constant of the yaw-rate response (default {d.yaw_tau_s:g})')
    g.add_argument('--node-delay-ms', type=float, default=d.node_delay_ms,
                   help='detection arrival to correction at the autopilot: processing and '
                   f'transport (default {d.node_delay_ms:g})')
    g.add_argument('--spread-deg', type=float, default=d.spread_deg,
                   help='UGV goals within +-this of the initial heading '
                   f'(default {d.spread_deg:g})')
    g.add_argument('--crossing-speed', type=float, nargs=2, default=d.crossing_speed_m_s,
                   metavar=('MIN', 'MAX'), help='m/s of the fast crossings (default '
                   f'{d.crossing_speed_m_s[0]:g} {d.crossing_speed_m_s[1]:g})')
    g.add_argument('--crossing-distance', type=float, nargs=2, default=d.crossing_distance_m,
                   metavar=('MIN', 'MAX'), help='distance of the crossings from the UAV, m '
                   f'(default {d.crossing_distance_m[0]:g} {d.crossing_distance_m[1]:g})')
    g.add_argument('--pass-distance', type=float, nargs=2, default=d.pass_distance_m,
                   metavar=('MIN', 'MAX'), help='closest approach of a close pass, m (default '
                   f'{d.pass_distance_m[0]:g} {d.pass_distance_m[1]:g})')
    g.add_argument('--keep-out-m', type=float, default=d.keep_out_m,
                   help='the scripted UGV stops rather than come nearer the point below the '
                   'UAV (nearer, it leaves through the bottom of the image whatever the yaw; '
                   f'default {d.keep_out_m:g})')
    g.add_argument('--ugv-accel', type=float, default=d.ugv_accel_m_s2, metavar='M_S2',
                   help=f'scripted UGV: |acceleration| (default {d.ugv_accel_m_s2:g})')
    g.add_argument('--ugv-turn-rate-deg-s', type=float, default=d.ugv_turn_rate_deg_s,
                   help='scripted UGV: turn rate in place between legs (default '
                   f'{d.ugv_turn_rate_deg_s:g})')
    g.add_argument('--mix', default=','.join(f'{k}={w:g}' for k, w in d.mix),
                   metavar='KIND=W,...', help='leg kinds and weights of the mixed scenario: '
                   'waypoint (a scripted leg to a random goal; not the arena scenario), '
                   'crossing, stop_reverse, close_pass (default %(default)s)')
    g.add_argument('--standoff-m', type=float, default=d.standoff_m,
                   help='also translate (on motion capture) to keep this distance from the '
                   f'UGV, tilting to accelerate (--tilt); 0 = hover in place (default '
                   f'{d.standoff_m:g})')
    g.add_argument('--standoff-gain', type=float, default=d.standoff_gain,
                   help=f'speed command per metre of distance error, 1/s (default '
                   f'{d.standoff_gain:g})')
    g.add_argument('--max-speed-m-s', type=float, default=d.max_speed_m_s,
                   help=f'stand-off speed clamp (default {d.max_speed_m_s:g})')
    g.add_argument('--speed-tau-s', type=float, default=d.speed_tau_s,
                   help=f'time constant of the speed response (default {d.speed_tau_s:g})')


def _add_realism_arguments(group):
    """Add the realism options to an argparse group (defaults: FlightConfig's)."""
    for _, option, default, text in REALISM_OPTIONS:
        group.add_argument(option, type=float, default=default,
                           help=f'{text} (default {default:g})')


def _add_node_and_output_arguments(p, n):
    """Add the node settings, --live and --record."""
    n.add_argument('--lost-target-behavior', choices=('silent', 'zero'), default='silent',
                   help='silent: the node says nothing and the last command holds; zero: the '
                   'node publishes 0.0 and the turn stops (default silent)')
    n.add_argument('--node-param', action='append', default=[], metavar='NAME=VALUE',
                   help='any other node setting: ' + ', '.join(FLIGHT_NODE_SETTINGS))
    o = p.add_argument_group('live node and recording')
    o.add_argument('--live', action='store_true',
                   help='also fly each model with the real yaw_node process over loopback '
                   'DDS and compare with the in-process flight')
    o.add_argument('--live-clock', choices=('sim', 'wall'), default='sim',
                   help="--live's clock: sim (the node runs on the flight's /clock and the "
                   'flight waits for its answers: the same whatever the load) or wall (in '
                   'real time: a pacing check) (default sim)')
    o.add_argument('--record', metavar='BAG',
                   help='write one flight as a rosbag2 recording (poses, detections, '
                   'CameraInfo, the gyro on /imu) that extract/evaluate/benchmark and '
                   'replay --prediction read')
    o.add_argument('--record-controller', metavar='NAME',
                   help="which controller's flight --record writes (default: the first; seed "
                   'SEED)')


def node_settings(args: Any) -> dict[str, Any]:
    """Return the node's settings for the flight (live.SETTINGS names), checked."""
    overrides = {'lost_target_behavior': args.lost_target_behavior}
    overrides.update(node_overrides(args.node_param, FLIGHT_NODE_SETTINGS,
                                    'a node setting a flight uses'))
    return default_settings(**overrides)


def flight_from_args(args: Any) -> Any:
    """Return FlightConfig from the parsed options."""
    return FlightConfig(
        scenario=args.scenario, gain=args.gain, max_yaw_rate_deg_s=args.max_yaw_rate_deg_s,
        yaw_tau_s=args.yaw_tau_s, node_delay_ms=args.node_delay_ms,
        spread_deg=args.spread_deg, crossing_speed_m_s=tuple(args.crossing_speed),
        crossing_distance_m=tuple(args.crossing_distance),
        pass_distance_m=tuple(args.pass_distance), keep_out_m=args.keep_out_m,
        ugv_accel_m_s2=args.ugv_accel, ugv_turn_rate_deg_s=args.ugv_turn_rate_deg_s,
        mix=_mix(args.mix),
        standoff_m=args.standoff_m,
        standoff_gain=args.standoff_gain, max_speed_m_s=args.max_speed_m_s,
        speed_tau_s=args.speed_tau_s, **realism_from_args(args)).validate()


def cmd_fly(args: Any, live_flyer: Callable[..., Any] | None = None) -> Any:
    """Run `fuzzy-yaw fly`; `live_flyer` flies --live (see register)."""
    if args.seeds < 1:
        raise SettingsError(f'--seeds must be at least 1, got {args.seeds}')
    require_eval_extra('fly (its figures)')
    plan = _plan(args)
    if args.live and live_flyer is None:
        raise SettingsError('--live needs the ROS layer (fuzzy-yaw fly through the CLI)')
    check_out_dir(args.out, 'fly', args.force)
    flights, live, recorded, t_fly = _fly_all(args, plan, live_flyer)
    result = _result(plan, flights, live, t_fly)
    _write_outputs(args, result, plan['at_best'], live, recorded)
    _check_live_outputs(result)


def _check_live_outputs(result):
    """Raise LiveFlightError when a live node's outputs were lost (written results say so)."""
    lost = []
    for name, v in result.get('live', {}).items():
        entry = v['node_counters'].get('outputs_lost') or {}
        if entry.get('count'):
            frames = ', '.join(str(k) for k in entry['frames'])
            lost.append(f"{name}: {entry['count']} of the node's outputs never arrived "
                        f'(frames without an answer: {frames or "-"})')
    if lost:
        raise LiveFlightError('fly --live lost outputs: ' + '; '.join(lost))


def _plan(args):
    """Everything to fly, checked before any flight: scene, loop, node, controllers, gains."""
    sim = SimConfig(**scene_from_args(args)).validate()
    fc = flight_from_args(args)
    settings = node_settings(args)
    builtin = [c.strip() for c in args.controllers.split(',') if c.strip()]
    model_paths = list(args.model) or [str(default_model_path())]
    controllers = controllers_from(model_paths, builtin)
    models = {c.name: load_model(c.model_path) for c in controllers if c.law == 'model'}
    if args.live and not models:
        raise SettingsError('--live flies the model files in the real node: give --model')
    gains = _gains(args.gains)
    return {'sim': sim, 'fc': fc, 'settings': settings, 'controllers': controllers,
            'models': models, 'record': _record_plan(args, controllers),
            'sweep': gains, 'gains': sorted(set(gains) | {fc.gain}),
            'seeds': [args.seed + i for i in range(args.seeds)]}


def _fly_all(args, plan, live_flyer):
    """Fly every (seed, controller, gain); --live and --record at the fixed --gain."""
    sim, fc, settings, seeds = plan['sim'], plan['fc'], plan['settings'], plan['seeds']
    controllers, record = plan['controllers'], plan['record']
    live_runs = len(plan['models']) if args.live else 0
    progress = StepBar(round(sim.seconds * (len(seeds) * len(controllers) * len(plan['gains'])
                                            + live_runs)), desc='fly', unit='sim s')
    t_start = time.perf_counter()
    flights = {(c.name, g): [] for c in controllers for g in plan['gains']}
    live, recorded = {}, None
    try:
        for seed in seeds:
            base = make_scenario(SimConfig(**dict(_fields(sim), seed=seed)), fc)
            for c in controllers:
                for g in plan['gains']:
                    scn = replace(base, flight=replace(fc, gain=g))
                    t0 = time.perf_counter()
                    node = in_process_node(c, plan['models'].get(c.name), scn, settings)
                    f = fly(scn, node, progress.segment(f'seed {seed} {c.name} gain {g:g}',
                                                        sim.seconds))
                    f.elapsed_s = time.perf_counter() - t0
                    flights[(c.name, g)].append(f)
                    if record and record[1] == c.name and seed == seeds[0] and g == fc.gain:
                        recorded = (scn, f)
            if args.live and seed == seeds[0]:
                for c in controllers:
                    if c.law == 'model':
                        live[c.name] = live_flyer(base, c, settings, progress.segment(
                            f'live {c.name}', sim.seconds), clock=args.live_clock)
    finally:
        progress.close()
    return flights, live, recorded, time.perf_counter() - t_start


def _result(plan, flights, live, t_fly):
    """Return results.json's content."""
    names = [c.name for c in plan['controllers']]
    sweep, at_best = sweep_results(flights, names, plan['sweep'], plan['fc'].gain,
                                   plan['seeds'])
    plan['at_best'] = at_best
    result = {
        'tool': 'fuzzy-yaw fly',
        'convention': 'bearings in degrees, positive = UGV to the right of the camera axis; '
                      'yaw rates in deg/s',
        'seeds': plan['seeds'],
        'config': _config(plan['sim'], plan['fc'], plan['settings'], plan['controllers']),
        'gains': plan['sweep'],
        **sweep,
        'targets': _targets(at_best, plan['controllers']),
        'elapsed_s': {'flights': t_fly,
                      'per_flight': [round(f.elapsed_s, 3) for fs in flights.values()
                                     for f in fs]},
    }
    if live:
        gain = plan['fc'].gain
        result['live'] = {name: _agreement(flights[(name, gain)][0], f)
                          for name, f in live.items()}
    return result


def _gains(text):
    """'2.5,4,8' -> (2.5, 4.0, 8.0), each positive and finite."""
    out = []
    for item in text.split(','):
        try:
            g = float(item)
        except ValueError:
            g = -1.0
        if not (math.isfinite(g) and g > 0):
            raise SettingsError(f'--gains {item.strip()!r}: expected positive numbers, '
                                'comma-separated')
        out.append(g)
    return tuple(dict.fromkeys(out))


def _mix(text):
    """'waypoint=0.35,crossing=0.25' -> (('waypoint', 0.35), ('crossing', 0.25))."""
    out = []
    for item in text.split(','):
        kind, sep, weight = item.strip().partition('=')
        try:
            out.append((kind, float(weight)))
        except ValueError:
            raise SettingsError(f'--mix {item!r}: expected KIND=WEIGHT') from None
        if not sep:
            raise SettingsError(f'--mix {item!r}: expected KIND=WEIGHT')
    return tuple(out)


def _fields(cfg):
    return {f.name: getattr(cfg, f.name) for f in fields(cfg)}


def _record_plan(args, controllers):
    """(bag path, controller name) or None; refuse a bad choice before flying."""
    if not args.record:
        if args.record_controller:
            raise SettingsError('--record-controller needs --record BAG')
        return None
    names = [c.name for c in controllers]
    name = args.record_controller or names[0]
    if name not in names:
        raise SettingsError(f'--record-controller {name}: not one of the flown controllers '
                            f'({", ".join(names)})')
    out = args.record
    if os.path.exists(out) and (not os.path.isdir(out) or os.listdir(out)):
        raise SettingsError(f'--record {out}: exists (give a new bag directory)')
    return out, name


def _config(sim, fc, settings, controllers):
    record = config_record(sim, fc, settings)
    # results.json keeps its key 'kind' (earlier results read alike)
    record['controllers'] = [{'name': c.name, 'kind': c.law, 'model': c.model_path or None}
                             for c in controllers]
    return record


def _targets(flights, controllers):
    """Each controller (at its best gain) against the oracle: in-view and bearing-RMS ratios."""
    if 'oracle' not in flights:
        return {}
    oracle = flight_metrics(flights['oracle'])
    out = {}
    for c in controllers:
        if c.name == 'oracle':
            continue
        m = flight_metrics(flights[c.name])
        ratio = (m['in_view_fraction'] / oracle['in_view_fraction']
                 if oracle['in_view_fraction'] else None)
        rms = (m['bearing_rms_deg'] / oracle['bearing_rms_deg']
               if m['bearing_rms_deg'] is not None and oracle['bearing_rms_deg'] else None)
        out[c.name] = {'in_view_vs_oracle': ratio, 'bearing_rms_vs_oracle': rms}
    return out


def _agreement(in_process, live):
    """How a live flight compares with the in-process one of the same scenario."""
    a, b = in_process.in_view, live.in_view
    return {'metrics': flight_metrics(live),
            'in_view_frames': int(b.sum()), 'in_process_in_view_frames': int(a.sum()),
            'in_view_difference_fraction': abs(int(a.sum()) - int(b.sum())) / len(a),
            'frames_classified_differently': int((a != b).sum()),
            'outputs': len(live.outputs), 'in_process_outputs': len(in_process.outputs),
            'node_counters': live.node_counters}


def _write_outputs(args, result, flights, live, recorded):
    out = args.out
    with staged_directory(out) as tmp_dir:
        write_marker(tmp_dir, 'fly')
        figures = flight_report.make_figures(tmp_dir, result, flights)
        result['figures'] = figures
        if recorded is not None:
            scn, f = recorded
            counts = write_flight_bag(scn, f, args.record)
            result['record'] = {'bag': args.record, 'controller': f.controller,
                                'seed': scn.sim.seed, 'messages': counts}
        atomic_write_text(os.path.join(tmp_dir, 'report.md'),
                          flight_report.report_markdown(result))
        atomic_write_text(os.path.join(tmp_dir, 'results.json'),
                          json.dumps(_finite(result), indent=2, sort_keys=False) + '\n')
    print(flight_report.terminal_table(result))
    print(f'{len(result["seeds"])} seed(s) x {len(flights)} controller(s) in '
          f'{result["elapsed_s"]["flights"]:.1f} s; report: {os.path.join(out, "report.md")}')
    if 'record' in result:
        print(f'recorded {result["record"]["controller"]} (seed {result["record"]["seed"]}) '
              f'-> {args.record}')


def _finite(value):
    """Return NaN and infinities as null: results.json stays strict JSON."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value
