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
The install layouts `ros2 run` relies on: colcon build, and pip install.

colcon builds this package into a temp dir; the installed yaw_node is started
as a child process (own process group, stopped with SIGINT) and must answer a
Detection2DArray with a yaw. Cross-process DDS: wait for the match, never sleep.
"""

import math
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys

import numpy as np
import pytest
from ros_fixtures import child_env, detection_array, REPO, RosHarness, YawProbe

PYSITE = f'lib/python{sys.version_info.major}.{sys.version_info.minor}/site-packages'
VENV_BIN = Path(sys.executable).parent


@pytest.fixture(scope='module')
def colcon_install(tmp_path_factory):
    base = tmp_path_factory.mktemp('colcon')
    env = child_env({'AMENT_PREFIX_PATH': sys.prefix, 'CMAKE_PREFIX_PATH': sys.prefix,
                     'PATH': os.pathsep.join([str(VENV_BIN), os.environ.get('PATH', '')])})
    proc = subprocess.run(
        [str(VENV_BIN / 'colcon'), 'build', '--base-paths', str(REPO),
         '--packages-select', 'fuzzy_yaw_ros', '--build-base', str(base / 'build'),
         '--install-base', str(base / 'install'), '--event-handlers', 'console_direct-'],
        cwd=base, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return base / 'install' / 'fuzzy_yaw_ros'


def test_colcon_install_layout(colcon_install):
    pkg = colcon_install
    for name in ('yaw_node', 'yaw_lifecycle_node'):
        exe = pkg / 'lib/fuzzy_yaw_ros' / name
        assert exe.is_file() and os.access(exe, os.X_OK), name
    assert (pkg / 'share/ament_index/resource_index/packages/fuzzy_yaw_ros').is_file()
    assert (pkg / 'share/fuzzy_yaw_ros/package.xml').is_file()
    assert (pkg / 'share/fuzzy_yaw_ros/params/yaw_node.yaml').is_file()
    assert (pkg / 'share/fuzzy_yaw_ros/launch/yaw_node.launch.py').is_file()
    assert (pkg / PYSITE / 'fuzzy_yaw_ros/ros/yaw_node.py').is_file()
    assert (pkg / PYSITE / 'fuzzy_yaw_ros/py.typed').is_file()    # for users' type checkers


def test_installed_node_answers_over_dds(colcon_install, vision_msgs_install):
    """ros2 run's executable, default (camera) model found through the ament index share dir."""
    from fuzzy_yaw_ros.core import load_model
    from fuzzy_yaw_ros.core.camera import camera_features
    from fuzzy_yaw_ros.data.cameras import model_cameras
    pkg = colcon_install
    shipped = pkg / 'share/fuzzy_yaw_ros/params/sugeno_camera.json'
    model = load_model(shipped)
    camera = model_cameras(model)[0]          # its training camera: calibrated, pitch in force
    env = child_env({
        'PYTHONPATH': os.pathsep.join([str(pkg / PYSITE), os.environ.get('PYTHONPATH', '')]),
        'PATH': os.pathsep.join([str(VENV_BIN), os.environ.get('PATH', '')]),
    }, vision_msgs=vision_msgs_install)
    env['AMENT_PREFIX_PATH'] = os.pathsep.join([str(pkg), env['AMENT_PREFIX_PATH']])
    from sensor_msgs.msg import CameraInfo
    from vision_msgs.msg import Detection2DArray
    info = CameraInfo(width=int(camera.width), height=int(camera.height),
                      distortion_model=camera.distortion_model, d=list(camera.coefficients),
                      k=[camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0, 1.0])
    ros = RosHarness()
    child = subprocess.Popen([str(pkg / 'lib/fuzzy_yaw_ros/yaw_node')],
                             env=env, start_new_session=True, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True)
    try:
        probe = YawProbe(ros, Detection2DArray)
        matched = ros.spin_until(lambda: probe.det_pub.get_subscription_count() > 0
                                 and probe.info_pub.get_subscription_count() > 0
                                 and probe.sub.get_publisher_count() > 0, timeout=30)
        assert matched, 'the installed yaw_node never matched our endpoints'
        box = (300, 200, 360, 260)

        def publish():
            probe.info_pub.publish(info)
            probe.det_pub.publish(detection_array([box]))
        yaw = probe.publish_until_answered(publish)
        expected = model.predict(camera_features(np.array([box], float), camera))[0]
        assert yaw == pytest.approx(-math.radians(expected), abs=1e-9)
    finally:
        ros.close()
        if child.poll() is None:
            os.killpg(child.pid, signal.SIGINT)
        out, _ = child.communicate(timeout=30)
    assert child.returncode == 0, out
    assert str(shipped) in out  # the startup line names the model it found


def test_pip_install_puts_an_executable_in_lib(tmp_path):
    src = tmp_path / 'src'
    src.mkdir()
    for name in ('setup.py', 'setup.cfg', 'package.xml', 'resource', 'fuzzy_yaw_ros', 'params',
                 'scripts', 'launch'):
        path = REPO / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=shutil.ignore_patterns('__pycache__'))
        else:
            shutil.copy2(path, src / name)
    prefix = tmp_path / 'prefix'
    venv_script = Path(sys.prefix) / 'bin' / 'fuzzy-yaw'
    had_script = venv_script.exists()
    # --ignore-installed: without it pip uninstalls the venv's own (editable) install first.
    # --no-build-isolation: build with the venv's setuptools; the tests run without a network.
    proc = subprocess.run([sys.executable, '-m', 'pip', 'install', '--no-deps',
                           '--ignore-installed', '--no-build-isolation', '--no-index', '--quiet',
                           '--prefix', str(prefix), str(src)],
                          env=child_env(), capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert venv_script.exists() == had_script, 'pip touched the venv install'
    exe = prefix / 'lib/fuzzy_yaw_ros/yaw_node'
    assert exe.is_file() and os.access(exe, os.X_OK)
    assert (prefix / 'share/ament_index/resource_index/packages/fuzzy_yaw_ros').is_file()
    assert (prefix / 'share/fuzzy_yaw_ros/params/yaw_node.yaml').is_file()
    assert (prefix / 'share/fuzzy_yaw_ros/launch/yaw_node.launch.py').is_file()
    env = child_env({'PYTHONPATH': str(prefix / PYSITE),
                     'PATH': os.pathsep.join([str(VENV_BIN), os.environ.get('PATH', '')])})
    run = subprocess.run([str(exe), '--ros-args', '-p', f'model_path:={tmp_path}/none.json'],
                         env=env, capture_output=True, text=True, timeout=60)
    assert run.returncode != 0
    assert run.stderr.strip().startswith('yaw_node: error:') and 'none.json' in run.stderr
    assert 'Traceback' not in run.stderr
