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
`fuzzy-yaw`: the parser and the model commands (fit, evaluate, split, predict, explain).

Model space throughout (docs/conventions.md). Bad input or an interruption ends in one line
on stderr (status 2; SIGINT 130, SIGTERM 143) with no output file; writes are atomic.
"""

import argparse
import json
import os
import signal
import sys
import threading
from typing import Any, Sequence

import numpy as np

from . import argtypes, benchmark, calibration, data as data_commands, fly_live, replay, transfer
from .options import add_source_arguments
from .. import __version__
from ..atomic import all_or_none, atomic_write_text, check_outputs
from ..core import compute_metrics, conventions, load_model, save_model
from ..core.camera import camera_features, CAMERA_INPUTS, CameraModel
from ..core.features import box_features, MODEL_INPUTS, model_inputs
from ..core.kinds import FEATURE_SETS, kinds_of, model_class, MODEL_KINDS
from ..core.metrics import format_metrics
from ..core.rules import antecedent_text
from ..core.training_range import (outside_inputs_text, outside_one, outside_rows, outside_text,
                                   train_fraction_text)
from ..data.cameras import (distinct_cameras_text, dropped_rays_text,
                            is_camera_model, mismatch_text, model_cameras, own_camera,
                            platform_known, platforms_record, predict_samples, sample_cameras,
                            sample_inputs, samples_camera_features, size_mismatch_text,
                            training_pitch, usable_camera_samples, warn_if_foreign_camera)
from ..data.csv_io import read_samples_csv, write_rows_csv
from ..data.digest import sha256_of
from ..data.sources import config_from_args, load_samples, SAMPLE_INPUTS
from ..data.uncertainty import (fit_camera_interval, fit_interval, interval_metrics,
                                interval_text)
from ..errors import FuzzyYawError
from ..eval.protocol import split_indices

CONVENTION = conventions.SUMMARY[conventions.RELATIVE]
MIN_CALIBRATION = 50     # samples: fewer and fit calibrates no interval

# Modules that add their own subcommands: each has register(subparsers).
# They must not import rclpy (or other heavy modules) at import time.
EXTRA_COMMAND_MODULES = (benchmark, fly_live, transfer, calibration, data_commands, replay)


def _fit_model(kind, features, samples, camera_inputs=None):
    """
    Fit `kind` on the `features` set of the samples (cameras recorded on the model).

    The model gets its 90 % interval (core.uncertainty) from out-of-fold residuals.
    """
    cls = model_class(kind, features)
    if cls is None:
        kinds = kinds_of(features)
        raise FuzzyYawError(f'--features {features} has a {" or ".join(kinds)} model only '
                            f'(--model {" or ".join(kinds)})')
    cams = sample_cameras(samples)
    if features == 'camera':
        if camera_inputs is None:
            camera_inputs = samples_camera_features(samples, '--features camera')
        inputs = camera_inputs
    else:
        if len(cams) > 1:
            print(f'warning: fitting paper (image-normalised) features on {len(cams)} '
                  f'cameras: {distinct_cameras_text(cams)}; their features do not mean the '
                  f'same; consider --features camera', file=sys.stderr)
        inputs = samples.X
    model = cls().fit(inputs, samples.yaw_deg)
    if features == 'camera' and kind == 'sugeno':
        model.platform_geometry_ = platform_known(samples)
    if len(samples) >= MIN_CALIBRATION:
        model.interval_ = fit_interval(cls, model, inputs, samples.yaw_deg)
        if features == 'camera' and kind == 'sugeno':   # its interval on other cameras
            model.camera_interval_ = fit_camera_interval(model, samples, inputs)
    model.cameras_ = cams
    return model


def _camera_samples(samples, what):
    """usable_camera_samples, with the dropped boxes said on stderr: (samples, inputs, counts)."""
    n = len(samples)
    samples, inputs, dropped = usable_camera_samples(samples, what)
    if dropped:
        print(f'note: {dropped_rays_text(dropped, n)}', file=sys.stderr)
    return samples, inputs, dropped


def cmd_fit(args: Any) -> None:
    samples = load_samples(args)
    inputs = dropped = None
    if args.features == 'camera' and args.model == 'sugeno':
        samples, inputs, dropped = _camera_samples(samples, '--features camera')
    if args.features == 'camera':
        _warn_level_camera(args, samples)
    model = _fit_model(args.model, args.features, samples, inputs)
    model.label_mode = samples.label_mode
    pred, side = predict_samples(model, samples, inputs)
    train = compute_metrics(samples.yaw_deg, pred, side, model.train_cx_median_,
                            to_right=conventions.TO_RIGHT[model.label_mode])
    provenance = {
        'source': samples.source,
        'n_samples': len(samples),
        'training_metrics': train,
        'command': argtypes.recorded_command(args),
        'fitted_on': 'all samples',
    }
    if dropped:
        provenance['dropped_no_bearing'] = dropped
    platforms = platforms_record(samples)
    if platforms is not None and args.features == 'camera':
        provenance['platforms'] = platforms
    provenance.update(samples.provenance or {})
    if args.csv:
        provenance['source_sha256'] = sha256_of(args.csv)
    rank = model.regression_rank()
    if rank is not None:
        provenance['rank'] = rank
    save_model(model, args.out, provenance)
    rank_text = '' if rank is None else f', regression rank {rank}/108'
    features = ' (camera features)' if args.features == 'camera' else ''
    print(f'fitted {model.kind}{features} on {len(samples)} samples{rank_text} -> {args.out}')
    if model.label_mode != conventions.RELATIVE:
        print(f'note: {model.label_mode} labels, so the model predicts '
              f'{conventions.SUMMARY[model.label_mode]}; its file says so')
    if args.features == 'paper' and rank is not None and rank < 108:
        print(f'note: the design is rank-deficient ({rank}/108); lstsq gives the '
              f'minimum-norm coefficients')
    print('training fit: ' + format_metrics(train))


def _warn_level_camera(args, samples):
    """Warn, as evaluate does, when a camera model is fitted at pitch 0 that nobody gave."""
    cameras = [c for c, _ in sample_cameras(samples)] if samples.cameras else []
    if not cameras or any(c.pitch_deg != 0.0 for c in cameras) or (
            config_from_args(args).camera_pitch_deg is not None):   # given, if only 0
        return
    print("warning: the data's camera pitch is 0 deg and no --camera-pitch was given, so this "
          'camera model is fitted for a level camera; if the camera was tilted and its mount '
          'not recorded (/tf_static, a CSV camera_pitch_deg), give --camera-pitch DEG '
          '(simulate pitches it 25 deg by default)', file=sys.stderr)


def _check_label_mode(args, model):
    """Refuse labels of another convention than the model's, unless --label-mode asks."""
    if getattr(args, 'label_mode', None):
        return
    labels = conventions.RELATIVE  # a CSV's, unless --label-mode says otherwise
    if args.bags:
        labels = config_from_args(args).label_mode  # a --config file may set it
    if labels != model.label_mode:
        source = ', '.join(args.csv or args.bags)
        raise FuzzyYawError(
            f'{args.model} was fitted on {model.label_mode} labels '
            f'({conventions.TEXT[model.label_mode]}), {source} has {labels} labels '
            f'({conventions.TEXT[labels]}); give --label-mode {model.label_mode} to label the '
            'data as the model was')


def cmd_evaluate(args: Any) -> None:
    model = load_model(args.model)
    _check_label_mode(args, model)
    samples = load_samples(args)
    warn_if_foreign_camera(model, samples, sys.stderr)
    dropped = None
    if is_camera_model(model):
        samples, inputs, dropped = _camera_samples(samples, 'this camera-feature model')
    else:
        inputs = sample_inputs(model, samples)
    pred, side = predict_samples(model, samples, inputs)
    metrics = compute_metrics(samples.yaw_deg, pred, side, model.train_cx_median_,
                              to_right=conventions.TO_RIGHT[model.label_mode])
    metrics.update(interval_metrics(model, inputs, samples.yaw_deg, pred,
                                    samples if is_camera_model(model) else None))
    if dropped is not None:
        metrics['dropped_no_bearing'] = dropped
    with all_or_none():
        if args.predictions:
            if samples.rows is not None:
                fields = list(samples.fieldnames) + ['yaw_pred_deg']
                rows = [dict(r, yaw_pred_deg=repr(float(p))) for r, p in zip(samples.rows, pred)]
            else:
                rows = [dict(r, yaw_pred_deg=repr(float(p)))
                        for r, p in zip(samples.to_rows(), pred)]
                fields = list(rows[0].keys())
            write_rows_csv(args.predictions, fields, rows)
        if args.json:
            atomic_write_text(args.json, json.dumps(metrics, indent=2) + '\n')
    print(f'{model.kind} model {args.model} on {samples.source} '
          f'({conventions.SUMMARY[model.label_mode]})')
    if samples.label_mode != model.label_mode:
        print(f'note: {samples.label_mode} labels against a {model.label_mode} model, as asked '
              f'with --label-mode')
    print(format_metrics(metrics))
    if 'interval_coverage_90' in metrics:
        print(f"90% intervals: coverage {metrics['interval_coverage_90']:.3f}, mean width "
              f"{metrics['interval_width_90_deg']:.3f} deg")
    print(_outside_line(model, inputs))


def _outside_line(model, inputs):
    """Return how many input rows lie outside the model's training range, and what is normal."""
    out = outside_rows(model, inputs)
    return outside_text(int(out.sum()), len(out), model.train_out_of_range_fraction_)


def cmd_split(args):
    samples = read_samples_csv(args.csv, require_labels=False)
    train_idx, test_idx = split_indices(len(samples), args.seed, args.train_frac)
    with all_or_none():
        for path, idx in ((args.train, train_idx), (args.test, test_idx)):
            write_rows_csv(path, samples.fieldnames, [samples.rows[i] for i in idx])
    print(f'{len(samples)} rows, seed {args.seed}: {len(train_idx)} train -> {args.train}, '
          f'{len(test_idx)} test -> {args.test}')


def _one_camera(args, model):
    """
    Return the CameraModel of --camera/--distortion/--camera-pitch, or None.

    Without --camera-pitch a camera model gets its training pitch, as the
    node does without a /tf_static mount (camera_mount auto); stderr says which.
    """
    if args.camera is None:
        if args.distortion is not None or args.camera_pitch is not None:
            raise FuzzyYawError('--distortion and --camera-pitch need --camera FX FY CX CY')
        return None
    pitch, source = args.camera_pitch, '--camera-pitch'
    if pitch is None:
        pitch, source = training_pitch(model) if is_camera_model(model) else (0.0, 'default')
    if is_camera_model(model):
        print(f'note: camera pitch {pitch:g} deg ({source})', file=sys.stderr)
    fx, fy, cx, cy = args.camera
    return CameraModel(args.image[0], args.image[1], fx, fy, cx, cy,
                       tuple(args.distortion or ()), 'plumb_bob', pitch)


def _one_input(args, model):
    """Return (inputs for predict_one, shown names) of --box for this model."""
    camera = _one_camera(args, model)
    if is_camera_model(model):
        if camera is None:
            raise FuzzyYawError('a camera-feature model needs the intrinsics: --camera FX FY '
                                'CX CY (and --distortion, --camera-pitch if any)')
        f = camera_features(np.array([args.box]), camera)
        base = model.residual_inputs(f)[0, 0] if hasattr(model, 'residual_inputs') else f[0, 0]
        return ((float(base), float(f[0, 2]), float(f[0, 3]), float(f[0, 4]),
                 own_camera(model, camera)), CAMERA_INPUTS)
    cams = model_cameras(model)   # another camera: judged on the intrinsics, else the size
    text = (mismatch_text(cams, [camera]) if camera is not None else
            size_mismatch_text(cams, args.image) if cams else None)
    if text:
        print(text, file=sys.stderr)
    x = model_inputs(box_features(np.array([args.box]), args.image[0], args.image[1]))[0]
    return tuple(float(v) for v in x), MODEL_INPUTS


def cmd_predict(args: Any) -> None:
    model = load_model(args.model)
    x, names = _one_input(args, model)
    if model.label_mode != conventions.RELATIVE:  # stdout stays one number
        print(f'note: {conventions.SUMMARY[model.label_mode]} ({model.label_mode} label mode)',
              file=sys.stderr)
    box = model.training_box()
    if outside_one(x[0], x[1], x[2], box):  # x[:3]: the inputs the box bounds
        print(f'note: outside the training range: {outside_inputs_text(x[:3], box, names)}; '
              f'{train_fraction_text(model.train_out_of_range_fraction_)}', file=sys.stderr)
    pred = float(model.predict_one(*x))
    text = interval_text(model, x[:3], pred)     # stderr: stdout stays one number
    if text:
        print(f'note: {text}', file=sys.stderr)
    print(repr(pred))


def cmd_explain(args: Any) -> None:
    model = load_model(args.model)
    box_lines = []
    if args.box:   # the box first: a bad --box is one line, with nothing printed before it
        if not args.image:
            raise FuzzyYawError('--box needs --image W H')
        box_lines = _explain_box(model, *_one_input(args, model))
    print(f'{model.kind} model {args.model} ({conventions.SUMMARY[model.label_mode]})')
    print('provenance: ' + json.dumps(model.provenance, sort_keys=True))
    print('membership functions:')
    for line in model.membership_text():
        print('  ' + line)
    print('rules:')
    for line in model.rules_text():
        print('  ' + line)
    for line in box_lines:
        print(line)


def _explain_box(model, x, names):
    """Return the lines of one box: inputs, yaw, and the rules that fire, named as listed."""
    shown = ' '.join(f'{n}={v:.6g}' for n, v in zip(names, x))
    lines = [f'input {shown} -> yaw {model.predict_one(*x):+.4f} deg']
    if is_camera_model(model):   # the parts predict_one adds, with rules_text's I01 / B01
        groups = [(f' of the {name} rules', name[0].upper(), model.part_strengths(part, x[:3])[0])
                  for name, part in model.parts_used(x[3], x[4])]
        if not groups:
            lines.append('a border box of another camera: the pinhole bearing alone, no rule '
                         'is used')
    else:
        strengths = model.firing_strengths(x[:3])
        groups = [('', 'R', strengths[0] if isinstance(strengths, tuple) else strengths)]
    for part, prefix, w in groups:
        lines.append(f'firing strengths{part} (non-zero):')
        for i in np.argsort(-w):
            if w[i] > 0:
                text = antecedent_text(i).replace('c_x', names[0], 1)
                lines.append(f'  {prefix}{i + 1:02d} {w[i]:.6f}  {text}')
    return lines


def _add_camera_arguments(p):
    p.add_argument('--camera', nargs=4, type=argtypes.finite, metavar=('FX', 'FY', 'CX', 'CY'),
                   help='camera intrinsics in pixels (camera-feature models need them; a '
                   'paper model warns when they differ from its training camera)')
    p.add_argument('--distortion', nargs=5, type=argtypes.finite,
                   metavar=('K1', 'K2', 'P1', 'P2', 'K3'),
                   help='plumb_bob distortion (default none)')
    p.add_argument('--camera-pitch', type=argtypes.finite, metavar='DEG',
                   help='camera mounting down-tilt, degrees, positive = looking down '
                   "(default: a camera-feature model's training pitch, as the node uses; "
                   '0 for a paper model)')


def _check_paths(args):
    """Check the paths named by argtypes.paths() before the command reads anything."""
    names = getattr(args, 'output_args', ())
    if names:
        check_outputs({n: getattr(args, n, None) for n in names},
                      {n: getattr(args, n, None) for n in args.input_args}, args.output_dirs)


class OneLineParser(argparse.ArgumentParser):
    """Usage errors in one line (`fuzzy-yaw split: error: ...`), exit status 2."""

    def error(self, message: str) -> Any:
        self.exit(2, f'{self.prog}: error: {message} (see {self.prog} --help)\n')


def build_parser() -> OneLineParser:
    parser = OneLineParser(
        prog='fuzzy-yaw', description='Fit, evaluate and explain fuzzy yaw models '
        f'(Mamdani and Takagi-Sugeno) from bounding boxes. Convention: {CONVENTION}.')
    parser.add_argument('--version', action='version', version=f'fuzzy_yaw_ros {__version__}')
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')

    p = sub.add_parser('fit', help='fit a model on all samples and write a model file')
    add_source_arguments(p)
    p.add_argument('--model', choices=sorted(MODEL_KINDS), required=True)
    p.add_argument('--features', choices=FEATURE_SETS, default='paper',
                   help="paper (default): the paper's image-normalised c_x, area, "
                   'aspect_ratio, bit-exact; camera: the undistorted, pitch-corrected pinhole '
                   'bearing plus a 27-rule TS residual on focal-free area and aspect ratio '
                   '(needs the intrinsics; sugeno only; transfers to other calibrated '
                   'cameras). Paper features on data from more than one camera: a warning '
                   'naming the cameras, the fit goes on')
    p.add_argument('--out', required=True, metavar='MODEL.json')
    p.set_defaults(func=cmd_fit, **argtypes.paths(inputs=SAMPLE_INPUTS, outputs=('out',)))

    p = sub.add_parser('evaluate', help='metrics of a model file on labelled samples')
    add_source_arguments(p)
    p.add_argument('--model', required=True, metavar='MODEL.json')
    p.add_argument('--predictions', metavar='PRED.csv',
                   help='write the input rows with a yaw_pred_deg column')
    p.add_argument('--json', metavar='METRICS.json', help='write the metrics as JSON')
    p.set_defaults(func=cmd_evaluate,
                   **argtypes.paths(inputs=SAMPLE_INPUTS + ('model',),
                                    outputs=('predictions', 'json')))

    p = sub.add_parser('split', help="the paper's seeded 70/30 split of a samples CSV")
    p.add_argument('--csv', required=True, metavar='ALL.csv')
    p.add_argument('--seed', type=argtypes.seed, required=True)
    p.add_argument('--train-frac', type=argtypes.open_fraction, default=0.7,
                   help='fraction of the rows for train, strictly between 0 and 1 (default 0.7)')
    p.add_argument('--train', required=True, metavar='TRAIN.csv')
    p.add_argument('--test', required=True, metavar='TEST.csv')
    p.set_defaults(func=cmd_split, **argtypes.paths(inputs=('csv',), outputs=('train', 'test')))

    p = sub.add_parser('predict', help='yaw for one box (degrees, positive right; positive '
                       'left for a model fitted with --label-mode paper)')
    p.add_argument('--model', required=True, metavar='MODEL.json')
    p.add_argument('--box', nargs=4, type=argtypes.finite, required=True,
                   metavar=('X1', 'Y1', 'X2', 'Y2'))
    p.add_argument('--image', nargs=2, type=argtypes.positive, required=True, metavar=('W', 'H'))
    _add_camera_arguments(p)
    p.set_defaults(func=cmd_predict)

    p = sub.add_parser('explain', help='the rule base, memberships and coefficients in words')
    p.add_argument('model', metavar='MODEL.json')
    p.add_argument('--box', nargs=4, type=argtypes.finite, metavar=('X1', 'Y1', 'X2', 'Y2'),
                   help="also show every rule's firing strength for this box")
    p.add_argument('--image', nargs=2, type=argtypes.positive, metavar=('W', 'H'),
                   help='the image size, with --box')
    _add_camera_arguments(p)
    p.set_defaults(func=cmd_explain)

    for module in EXTRA_COMMAND_MODULES:
        module.register(sub)
    for command in sub.choices.values():   # every --help names the defaults
        argtypes.name_defaults(command)
    return parser


class Terminated(KeyboardInterrupt):
    """
    SIGTERM as an exception, handled like Ctrl-C.

    `finally` blocks and atomic_open's cleanup run, which Python's default SIGTERM death skips.
    """


class _SigtermRaises:
    """
    The SIGTERM handler while a command runs: raise Terminated.

    Once disarmed (the command has ended; its one line is being printed) a SIGTERM is only
    remembered, and handed to the previous handler when that is back.
    """

    def __init__(self):
        self.armed, self.pending = True, False

    def __call__(self, signum, frame):
        if self.armed:
            raise Terminated()
        self.pending = True


def main(argv: Sequence[str] | None = None, release_signals: Any = None) -> int:
    """
    Run one command.

    Exit status 0, 2 on bad input, 128 + signal number (130 SIGINT, 143 SIGTERM) when interrupted,
    with one line on stderr.

    release_signals: the signal mask to restore once the handlers are in place
    (the executable holds SIGINT/SIGTERM while it imports; see entry.py).
    """
    sigterm = _SigtermRaises()
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous_sigterm = (signal.signal(signal.SIGTERM, sigterm) if in_main_thread
                        else None)  # only the main thread may install a handler
    who = 'fuzzy-yaw'
    try:
        parser = build_parser()  # imports the command modules: signals still held
        if release_signals is not None:  # a signal held meanwhile is raised here
            signal.pthread_sigmask(signal.SIG_SETMASK, release_signals)
        args = parser.parse_args(argv)
        args.command_line = tuple(sys.argv[1:] if argv is None else argv)  # for provenance
        who = f'fuzzy-yaw {args.command}'
        _check_paths(args)
        args.func(args)
        sys.stdout.flush()  # a closed pipe shows here, not at exit
        sigterm.armed = False
    except FuzzyYawError as exc:
        sigterm.armed = False
        print(f'{who}: error: {exc}', file=sys.stderr)
        return 2
    except BrokenPipeError as exc:
        sigterm.armed = False
        if exc.filename is not None:  # a FIFO given as an output file: a real error
            print(f'{who}: error: {exc.filename}: {exc.strerror}', file=sys.stderr)
            return 2
        # The reader has gone (`fuzzy-yaw info BAG | head -1`): nothing more to say.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # the exit's own flush must not fail again
        os.close(devnull)
        return 128 + signal.SIGPIPE
    except OSError as exc:
        sigterm.armed = False
        name = getattr(exc, 'filename', None)
        where = f'{name}: ' if name else ''
        print(f'{who}: error: {where}{exc.strerror or exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        sigterm.armed = False
        signum = signal.SIGTERM if isinstance(exc, Terminated) else signal.SIGINT
        print(f'{who}: interrupted ({signum.name})', file=sys.stderr)
        return 128 + signum
    finally:
        sigterm.armed = False
        if in_main_thread:
            signal.signal(signal.SIGTERM, previous_sigterm)
            if sigterm.pending:
                signal.raise_signal(signal.SIGTERM)
    return 0


if __name__ == '__main__':  # (the executables go through entry.py, which also holds signals)
    sys.exit(main())
