#!/usr/bin/env bash
# The Ubuntu 24.04 target: the camera, undistortion and live-pipeline tests (and the node in
# camera mode) again, with Noble's numpy 1.26 and OpenCV 4.6 (what apt's ROS 2 Jazzy runs
# with) instead of the pinned ones. A second venv, .venv-noble, holds only those two; every
# other library comes from .venv (a .pth file puts its site-packages after the venv's own).
# OpenCV 4.6's undistortPoints refused the termination criterion 5.x takes, and the node died.
# scripts/test.sh runs this after the suite; pytest arguments are passed on.
set -euo pipefail
cd "$(dirname "$0")/.."
NOBLE=.venv-noble
PINS=(numpy==1.26.4 opencv-python-headless==4.6.0.66)
base=$(.venv/bin/python -c 'import sys; print(sys._base_executable)')
site_of() { "$1" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])'; }
[ -x "$NOBLE/bin/python" ] || "$base" -m venv "$NOBLE"
if [ "$(cat "$NOBLE/.pins" 2>/dev/null)" != "${PINS[*]}" ]; then
  "$NOBLE/bin/python" -m pip install -q --disable-pip-version-check "${PINS[@]}"
  echo "${PINS[*]}" > "$NOBLE/.pins"
fi
pinned_site=$(site_of .venv/bin/python)
echo "$pinned_site" > "$(site_of "$NOBLE/bin/python")/zz_fuzzy_yaw_pinned_venv.pth"
# The ROS wheels' shared libraries (what their bootstrapper puts on LD_LIBRARY_PATH for .venv).
libs="$PWD/.venv/lib"
for d in "$pinned_site"/ros_*.libs; do [ -d "$d" ] && libs="$libs:$d"; done
export LD_LIBRARY_PATH="$libs${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
"$NOBLE/bin/python" -c 'import cv2, numpy, rclpy; print(f"noble target: numpy {numpy.__version__}, OpenCV {cv2.__version__}, rclpy from {rclpy.__file__}")'
"$NOBLE/bin/python" -c 'import cv2, numpy; assert (numpy.__version__, cv2.__version__) == ("1.26.4", "4.6.0")'
source scripts/ros_env.sh
export FUZZY_YAW_ALL_TESTS=1
isolated "$NOBLE/bin/python" -u -m pytest "$@" test/core/test_undistort.py test/core/test_camera.py \
  test/core/test_camera_model.py test/data/test_camera_mount.py test/ros/test_node_camera.py \
  test/core/test_rays.py test/core/test_core_math.py test/live/test_live.py \
  test/core/test_attitude_features.py
