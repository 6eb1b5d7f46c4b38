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

"""What a new user met first: warnings that were missing, texts that misled, docs that lied."""

import os
from pathlib import Path
import re
import signal
import subprocess
import sys

import bagkit
from fuzzy_yaw_ros import cli
from fuzzy_yaw_ros.core.camera import CameraModel
from fuzzy_yaw_ros.data.cameras import CAMERA_COLUMNS, camera_row_fields
from optional import need
import pytest
from synthetic import synthetic_boxes

PARAMS = Path(__file__).resolve().parents[1] / 'params'
PAPER, CAMERA_MODEL = str(PARAMS / 'sugeno.json'), str(PARAMS / 'sugeno_camera.json')
SHIPPED_CAMERA = ['--camera', '554.2562584220408', '554.2562584220408', '320', '240']


def camera_csv(path, pitch=0.0, n=300, seed=0):
    """Write a samples CSV with camera columns: one 640x480 camera at `pitch`."""
    cam = CameraModel(640, 480, 500.0, 500.0, 320.0, 240.0, pitch_deg=pitch)
    fields = camera_row_fields(cam)
    boxes, yaw = synthetic_boxes(n, seed, 640, 480)
    head = ['x1', 'y1', 'x2', 'y2', 'image_width', 'image_height', 'yaw_deg', *CAMERA_COLUMNS]
    lines = [','.join(head)]
    for b, t in zip(boxes, yaw):
        lines.append(','.join([*(repr(float(v)) for v in b), '640', '480', repr(float(t)),
                               *(fields[c] for c in CAMERA_COLUMNS)]))
    path.write_text('\n'.join(lines) + '\n')
    return path


@pytest.mark.parametrize('pitch, extra, warned', [
    (0.0, [], True), (0.0, ['--camera-pitch', '0'], False), (25.0, [], False)])
def test_fit_of_a_camera_model_warns_when_no_pitch_was_given_or_recorded(
        tmp_path, capsys, pitch, extra, warned):
    data = camera_csv(tmp_path / 's.csv', pitch)
    assert cli.main(['fit', '--csv', str(data), '--model', 'sugeno', '--features', 'camera',
                     '--out', str(tmp_path / 'm.json'), *extra]) == 0
    err = capsys.readouterr().err
    assert (("warning: the data's camera pitch is 0 deg and no --camera-pitch was given"
             in err) == warned), err
    assert err.count('warning:') == int(warned)


def test_predict_with_a_paper_model_on_another_image_size_warns_without_camera(capsys):
    """docs/camera.md promises the warning for another camera; the size alone tells it."""
    box = ['--box', '300', '200', '340', '260']
    assert cli.main(['predict', '--model', PAPER, *box, '--image', '1280', '720']) == 0
    err = capsys.readouterr().err
    assert 'warning: this paper-feature model was fitted on 640x480' in err
    assert 'the camera is 1280x720 (uncalibrated)' in err
    assert cli.main(['predict', '--model', PAPER, *box, '--image', '640', '480']) == 0
    assert 'warning' not in capsys.readouterr().err


def _strengths(out):
    """{header: [rule labels]} of explain's firing-strength blocks."""
    blocks, current = {}, None
    for line in out.splitlines():
        if line.startswith('firing strengths'):
            current = blocks.setdefault(line, [])
        elif current is not None and line.startswith('  '):
            current.append(line.split()[0])
    return blocks


def test_explain_of_a_camera_model_names_the_rules_it_lists_and_uses(capsys):
    border = ['--box', '0', '100', '60', '200', '--image', '640', '480', *SHIPPED_CAMERA]
    assert cli.main(['explain', CAMERA_MODEL, *border]) == 0
    out = capsys.readouterr().out
    listed = set(re.findall(r'^  ([IB]\d\d): IF', out, re.M))
    blocks = _strengths(out)
    assert list(blocks) == ['firing strengths of the interior rules (non-zero):',
                            'firing strengths of the border rules (non-zero):']
    assert all(label[0] == 'I' for label in blocks[list(blocks)[0]])
    assert all(label[0] == 'B' for label in blocks[list(blocks)[1]])
    assert {label for labels in blocks.values() for label in labels} <= listed
    inner = ['--box', '300', '200', '340', '260', '--image', '640', '480', *SHIPPED_CAMERA]
    assert cli.main(['explain', CAMERA_MODEL, *inner]) == 0
    assert list(_strengths(capsys.readouterr().out)) == [
        'firing strengths of the interior rules (non-zero):']
    assert cli.main(['explain', PAPER, *inner[:8]]) == 0
    blocks = _strengths(capsys.readouterr().out)
    assert list(blocks) == ['firing strengths (non-zero):']
    assert all(label.startswith('R') for label in blocks['firing strengths (non-zero):'])


def test_explain_box_without_camera_is_one_line_and_nothing_before(capsys):
    assert cli.main(['explain', CAMERA_MODEL, '--box', '0', '100', '60', '200',
                     '--image', '640', '480']) == 2
    out, err = capsys.readouterr()
    assert out == ''
    assert err.strip().splitlines()[-1].startswith(
        'fuzzy-yaw explain: error: a camera-feature model needs the intrinsics')


def test_config_keys_are_spelled_as_the_docs_and_max_message_mib_is_one(tmp_path, capsys):
    bag = bagkit.write_bag(tmp_path / 'bag', bagkit.scene(seconds=1.0), storage='sqlite3',
                           compression='message')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('camera_pitch_degrees: 25\n')
    assert cli.main(['extract', str(bag), '--out', str(tmp_path / 'x.csv'),
                     '--config', str(bad)]) == 2
    known = capsys.readouterr().err.strip().splitlines()[-1].split('known: ')[1].split(', ')
    assert {'camera_pitch', 'camera_yaw_offset', 'max_message_mib'} <= set(known)
    assert not {'camera_pitch_deg', 'camera_yaw_offset_deg'} & set(known)
    small = tmp_path / 'small.yaml'
    small.write_text('max_message_mib: 0.00001\ncamera_pitch: 0\n')
    assert cli.main(['extract', str(bag), '--out', str(tmp_path / 'x.csv'),
                     '--config', str(small)]) == 2
    assert 'more than 10 bytes' in capsys.readouterr().err
    assert cli.main(['extract', str(bag), '--out', str(tmp_path / 'x.csv'), '--config',
                     str(small), '--max-message-mib', '64']) == 0   # the flag wins
    (tmp_path / 'neg.yaml').write_text('max_message_mib: -1\n')
    assert cli.main(['extract', str(bag), '--out', str(tmp_path / 'y.csv'),
                     '--config', str(tmp_path / 'neg.yaml')]) == 2
    assert 'max_message_mib must be a positive number of MiB, got -1' in capsys.readouterr().err


def test_transfer_heat_map_labels_do_not_run_into_the_panel_before():
    need('matplotlib')
    import matplotlib.pyplot as plt
    from fuzzy_yaw_ros.eval import transfer
    names = ['sample_arena', 'hd70', 'wide100', 'tele45', 'qvga90']
    models = list(transfer.MODELS)
    results = {'models': models, 'labels': transfer.LABELS,
               'sessions': [{'name': n} for n in names],
               'mae_deg': {m: [[0.1 + i + j + k for j in range(5)] for i in range(5)]
                           for k, m in enumerate(models)}}
    fig = transfer.heatmap(results)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    axes = fig.axes[:len(models)]
    for k, ax in enumerate(axes):
        texts = [t for t in ax.get_yticklabels() + ax.get_xticklabels()
                 + [ax.yaxis.label, ax.xaxis.label] if t.get_visible() and t.get_text()]
        assert texts
        for other in axes[:k] + axes[k + 1:]:
            box = other.get_window_extent(renderer)
            for t in texts:
                assert not t.get_window_extent(renderer).overlaps(box), (t.get_text(), k)
    plt.close(fig)


def test_a_semicolon_csv_error_shows_the_header_it_read(tmp_path, capsys):
    data = tmp_path / 'semi.csv'
    data.write_text('x1;y1;x2;y2;image_width;image_height;yaw_deg\n1;2;30;40;640;480;1\n')
    assert cli.main(['evaluate', '--model', PAPER, '--csv', str(data)]) == 2
    err = capsys.readouterr().err
    assert "the header read: 'x1;y1;x2;y2;image_width;image_height;yaw_deg' " \
           '(semicolon-separated? the samples CSV is comma-separated)' in err


def test_normalised_box_coordinates_are_refused_with_the_reason(tmp_path, capsys):
    data = tmp_path / 'norm.csv'
    data.write_text('x1,y1,x2,y2,image_width,image_height,yaw_deg\n'
                    '0.1,0.2,0.3,0.4,640,480,1\n0.5,0.2,0.6,0.45,640,480,-1\n')
    assert cli.main(['evaluate', '--model', PAPER, '--csv', str(data)]) == 2
    assert capsys.readouterr().err.strip() == (
        f'fuzzy-yaw evaluate: error: {data}: every box lies within 0..1 (x1, y1, x2, y2): '
        'normalised coordinates? the columns are pixels: multiply by image_width and '
        'image_height')


def _readme_venv_node_line():
    """Return the README's pip-venv yaw_node command line (its continuation lines joined)."""
    text = (PARAMS.parent / 'README.md').read_text().replace('\\\n', ' ')
    line = next(ln.strip() for ln in text.splitlines()
                if ln.strip().startswith('yaw_node --ros-args'))
    return line.split('#')[0].split()


def test_the_readmes_pip_venv_node_line_answers_a_region_of_interest(ros):
    from ros_fixtures import child_env, CHILD_START_S, YawProbe
    args = _readme_venv_node_line()
    assert args[:2] == ['yaw_node', '--ros-args'] and 'detection_type:=roi' in args
    ns = f'/readme_{os.getpid()}'
    proc = subprocess.Popen([sys.executable, '-m', 'fuzzy_yaw_ros.ros.yaw_node', *args[1:],
                             '-r', f'__ns:={ns}'], cwd=PARAMS.parent, env=child_env(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        probe = YawProbe(ros, roi_topic=f'{ns}/detections/roi', yaw_topic=f'{ns}/yaw_correction',
                         info_topic=f'{ns}/camera/camera_info')
        probe.wait_matched(probe.roi_pub, CHILD_START_S)
        assert probe.publish_until_answered(lambda: probe.roi(300, 200, 340, 260)) != 0.0
    finally:
        os.killpg(proc.pid, signal.SIGINT)
        proc.communicate(timeout=10)


def _subparsers():
    import argparse
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices


@pytest.mark.parametrize('command', ['simulate', 'fly'])
def test_help_names_every_default(command):
    import argparse
    p = _subparsers()[command]
    p.format_help()
    for action in p._actions:
        d = action.default
        if (not action.option_strings or action.nargs == 0 or d is None or d is False
                or d == argparse.SUPPRESS or d == []):
            continue
        helptext = ' '.join((action.help % {'default': d} if action.help else '').split())
        assert 'default' in helptext, (action.option_strings, helptext)


def test_the_command_list_has_every_command():
    # The README links its one list of commands, docs/trainer.md's.
    assert '(docs/trainer.md)' in (PARAMS.parent / 'README.md').read_text()
    text = (PARAMS.parent / 'docs' / 'trainer.md').read_text()
    listed = set(re.findall(r'^fuzzy-yaw ([\w-]+) ', text, re.M))
    assert set(_subparsers()) <= listed, set(_subparsers()) - listed


def test_benchmark_docs_name_every_model_and_inference_is_in_microseconds(tmp_path, capsys):
    need('matplotlib')
    from fuzzy_yaw_ros.eval.benchmark import MODEL_NAMES, PINHOLE
    from synthetic import write_csv
    docs = (PARAMS.parent / 'docs' / 'benchmark.md').read_text()
    options = docs[docs.index('Options:'):docs.index('Output, in')]
    for name in (*MODEL_NAMES, PINHOLE):
        assert f'`{name}`' in options or f',{name}' in options or f'{name},' in options, name
    csv = write_csv(tmp_path / 's.csv', n=120)
    out = tmp_path / 'bench'
    assert cli.main(['benchmark', '--csv', str(csv), '--models', 'sugeno', '--splits', '1',
                     '--min-timing-seconds', '0', '--out', str(out)]) == 0
    table = capsys.readouterr().out
    assert 'Inference/sample (us)' in table and '(ms)' not in table
    assert 'Inference/sample (µs) this run' in (out / 'report.md').read_text()
