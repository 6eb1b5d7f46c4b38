#!/usr/bin/env bash
# Refit the shipped models from the shipped recording (test/test_shipped_models.py
# checks that the committed files are what this produces). The recording carries its
# camera mount on /tf_static (pitch 25 deg), so no --camera-pitch is needed.
set -euo pipefail
cd "$(dirname "$0")/.."
for kind in sugeno mamdani; do
  .venv/bin/python -m fuzzy_yaw_ros fit bags/sample_arena --model "$kind" \
    --out "params/$kind.json"
done
.venv/bin/python -m fuzzy_yaw_ros fit bags/sample_arena --model sugeno \
  --features camera --out params/sugeno_camera.json
