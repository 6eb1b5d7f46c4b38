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
Test-wide settings.

Network safety first: every rclpy process started by the tests (in-process or as a child) discovers
peers on localhost only and uses a domain id of its own, so parallel runs never meet.
"""

import os
from pathlib import Path
import signal
import sys

import pytest

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
# A test-specific domain: .ci/run sets one; otherwise derive one from the pid
# (ids 1-101: clear of the default 0, inside the range ROS 2 documents as safe).
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 101))

# A suite started in the background by a script (`bash scripts/test.sh &`) inherits SIGINT as
# ignored, and so would every command the tests start: the interrupt tests (Ctrl-C must give one
# line and exit 130) need the default disposition, which Python then turns into KeyboardInterrupt.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))
# The tests mirror the package (test/core, test/data, ...; the cross-cutting fuzz, hostile and
# fault suites in test/robustness); the helpers stay in test/. A test module may reuse another's
# data (test_jobs the camera sessions of test_camera_model): every test folder is importable.
HERE = Path(__file__).resolve().parent
for _folder in sorted(p for p in HERE.iterdir() if p.is_dir() and any(p.glob('test_*.py'))):
    if str(_folder) not in sys.path:
        sys.path.append(str(_folder))


def pytest_configure(config):
    """Put the caches beside pytest's own: the build directory under colcon test."""
    from workspace import cache_root, use_cache_root
    try:
        cache_dir = config.getini('cache_dir')
    except ValueError:            # -p no:cacheprovider: pytest's default place
        cache_dir = '.pytest_cache'
    use_cache_root(cache_root(config.rootpath, cache_dir))


@pytest.fixture(scope='module')
def scratch(tmp_path_factory):
    """One directory for a module's scratch files (hypothesis reruns a test many times)."""
    return tmp_path_factory.mktemp('scratch')


# -- ROS tests (helpers in ros_fixtures.py) --------------------------------------------------
@pytest.fixture(scope='session')
def model_files(tmp_path_factory):
    """{'sugeno': path, 'mamdani': path, 'sugeno_b': path (a different fit)}."""
    from fuzzy_yaw_ros.core import MamdaniYaw, save_model, SugenoYaw
    from synthetic import synthetic_training_set
    out = tmp_path_factory.mktemp('models')
    X, y = synthetic_training_set()
    paths = {}
    for name, model in (('sugeno', SugenoYaw()), ('mamdani', MamdaniYaw())):
        paths[name] = out / f'{name}.json'
        save_model(model.fit(X, y), paths[name], {'source': 'synthetic test set'})
    paths['sugeno_b'] = out / 'sugeno_b.json'
    save_model(SugenoYaw().fit(X, -y), paths['sugeno_b'], {'source': 'mirrored test set'})
    return paths


@pytest.fixture(scope='session')
def vision_msgs_install():
    """
    Build (or reuse the cached) vision_msgs stand-in and make it importable here.

    A build failure fails the tests that need it; nothing is skipped. A machine with the
    real vision_msgs (ROS 2 Jazzy's ros-jazzy-vision-msgs) uses it: None, nothing built.
    """
    from workspace import real_message_package
    if real_message_package('vision_msgs'):
        return None
    from ros_fixtures import vision_msgs_build
    install = vision_msgs_build.ensure_built()
    vision_msgs_build.activate(install)
    return install


def _stand_in(package, source_attr):
    """Return None when the machine has the real `package`, else its test-only build, activated."""
    from workspace import real_message_package
    if real_message_package(package):
        return None
    from ros_fixtures import vision_msgs_build
    install = vision_msgs_build.ensure_built(source=getattr(vision_msgs_build, source_attr))
    vision_msgs_build.activate(install, package)
    return install


@pytest.fixture(scope='session')
def yolo_msgs_install():
    """Build (or reuse) the yolo_msgs stand-in (test/yolo_msgs_compat) and make it importable."""
    return _stand_in('yolo_msgs', 'YOLO_MSGS')


@pytest.fixture(scope='session')
def tf2_msgs_install():
    """Build (or reuse) the tf2_msgs stand-in (test/tf2_msgs_compat) and make it importable."""
    return _stand_in('tf2_msgs', 'TF2_MSGS')


@pytest.fixture
def ros():
    """Return a private rclpy context and executor (ros_fixtures.RosHarness), closed afterwards."""
    from ros_fixtures import RosHarness
    harness = RosHarness()
    yield harness
    harness.close()
