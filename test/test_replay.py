"""`fuzzy-yaw replay` on a small simulated recording: live node vs offline model."""

import re
import subprocess
import sys

import pytest

from fuzzy_yaw_ros import cli
from ros_fixtures import REPO, child_env, vision_msgs_install  # noqa: F401


@pytest.fixture(scope='module')
def small_bag(tmp_path_factory):
    """A 4 s simulated arena recording and a Sugeno model fitted on it."""
    base = tmp_path_factory.mktemp('replay')
    bag = base / 'sim'
    assert cli.main(['simulate', '--out', str(bag), '--seconds', '4', '--seed', '3']) == 0
    model = base / 'sugeno.json'
    assert cli.main(['fit', str(bag), '--model', 'sugeno', '--out', str(model)]) == 0
    return bag, model


def _numbers(text):
    out = re.search(r'messages out: (\d+) yaw_correction \(expected (\d+)', text)
    diff = re.search(r'live vs offline: max \|difference\| (\S+) deg over (\d+)', text)
    assert out and diff, text
    return int(out[1]), int(out[2]), float(diff[1]), int(diff[2])


def test_replay_child_node_with_recorded_detection_arrays(small_bag, vision_msgs_install, tmp_path):
    bag, model = small_bag
    yaws = tmp_path / 'yaws.csv'
    proc = subprocess.run([sys.executable, '-m', 'fuzzy_yaw_ros.cli', 'replay', str(bag),
                           '--model', str(model), '--yaws', str(yaws)],
                          env=child_env(vision_msgs=vision_msgs_install), capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    assert 'Detection2DArray (raw, as recorded)' in text and 'RegionOfInterest' not in text
    got, expected, diff, n = _numbers(text)
    assert got == expected == n > 50
    assert diff <= 1e-9
    assert 'metrics vs motion capture, live' in text
    rows = yaws.read_text().splitlines()
    assert rows[0].startswith('stamp,') and len(rows) == n + 1


def test_replay_in_process_as_region_of_interest(small_bag, capsys):
    bag, model = small_bag
    assert cli.main(['replay', str(bag), '--model', str(model), '--roi', '--in-process']) == 0
    text = capsys.readouterr().out
    assert 'sensor_msgs/msg/RegionOfInterest' in text and '--roi given' in text
    got, expected, diff, n = _numbers(text)
    assert got == expected == n > 50
    assert diff <= 1e-9


def test_replay_bad_model_is_one_line(small_bag, tmp_path, capsys):
    bag, _ = small_bag
    assert cli.main(['replay', str(bag), '--model', str(tmp_path / 'none.json')]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('fuzzy-yaw replay: error:') and 'none.json' in err[0]


def test_replay_predicts_the_node_on_out_of_order_stamps_and_a_zero_camera_info(
        small_bag, vision_msgs_install, tmp_path):
    """A recording with one detection stamped before its predecessor and a CameraInfo of
    size 0: the node drops the first and ignores the second, and replay expects exactly that."""
    from bagkit import NS, T0, camera_info, detection_array, write_bag
    _, model = small_bag
    period = NS // 30
    msgs = [('/camera/camera_info', T0, camera_info(T0))]
    for i in range(1, 41):
        stamp = T0 + (i - 1 if i == 12 else i) * period - (period // 2 if i == 12 else 0)
        box = ('ugv', 0.9, 100.0 + 10 * i, 240.0, 80.0, 60.0)
        msgs.append(('/detections', T0 + i * period + 1, detection_array(stamp, [box])))
        if i == 20:
            msgs.append(('/camera/camera_info', T0 + i * period + 2,
                         camera_info(T0, width=0, height=0)))
    bag = write_bag(tmp_path / 'faulty', msgs)
    proc = subprocess.run([sys.executable, '-m', 'fuzzy_yaw_ros.cli', 'replay', str(bag),
                           '--model', str(model)],
                          env=child_env(vision_msgs=vision_msgs_install), capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    got, expected, diff, n = _numbers(proc.stdout)
    assert got == expected == n == 39
    assert diff <= 1e-9


def test_replay_without_model_uses_the_shipped_one_without_ament_prefix_path(
        small_bag, monkeypatch, capsys):
    bag, _ = small_bag
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    assert cli.main(['replay', str(bag), '--roi', '--in-process']) == 0
    text = capsys.readouterr().out
    assert 'sugeno model ' in text and str(REPO / 'params' / 'sugeno.json') in text
    got, expected, _, n = _numbers(text)
    assert got == expected == n > 50
