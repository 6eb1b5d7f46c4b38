#!/usr/bin/env bash
# The main job on the shipped sample: set up, then replay bags/sample_arena
# through the live yaw_node over loopback DDS with the shipped Sugeno model, and
# print messages in/out, live-vs-offline agreement and the metrics against the
# motion-capture labels. Extra arguments go to `fuzzy-yaw replay`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
# vision_msgs and tf2_msgs are not on PyPI: build the compatible interfaces (cached), so
# that replay publishes the recorded Detection2DArray messages as they are, and the
# recording's camera mount on /tf_static.
if [ ! -d /opt/ros/jazzy ]; then
  .venv/bin/python test/vision_msgs_compat/build.py --env-file .cache/vision_msgs/env.sh >/dev/null
  source .cache/vision_msgs/env.sh
  .venv/bin/python test/vision_msgs_compat/build.py --source test/tf2_msgs_compat \
    --env-file .cache/tf2_msgs/env.sh >/dev/null
  source .cache/tf2_msgs/env.sh
fi
source scripts/ros_env.sh
isolated .venv/bin/python -m fuzzy_yaw_ros replay bags/sample_arena "$@"
