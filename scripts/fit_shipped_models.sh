#!/usr/bin/env bash
# Refit the shipped models from the shipped recording (test/test_shipped_models.py
# checks that the committed files are what this produces).
set -euo pipefail
cd "$(dirname "$0")/.."
for kind in sugeno mamdani; do
  .venv/bin/python -m fuzzy_yaw_ros fit bags/sample_arena --camera-pitch 25 --model "$kind" \
    --out "params/$kind.json"
done
.venv/bin/python -m fuzzy_yaw_ros fit bags/sample_arena --camera-pitch 25 --model sugeno \
  --features camera --out params/sugeno_camera.json
