#!/usr/bin/env bash
# Set up and run the whole test suite (the README's test command; .ci/run calls it).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
source scripts/ros_env.sh
# setup.sh installed every optional test library: a test that would skip for want of
# one fails instead (test/optional.py), so this run, and CI's, never passes by skipping one.
# (One test still skips in the pip venv: launch_ros is not on the package index.)
export FUZZY_YAW_ALL_TESTS=1
isolated .venv/bin/python -u -m pytest "$@"
# The Ubuntu 24.04 target (numpy 1.26, OpenCV 4.6): the camera and pipeline tests again.
bash scripts/test_noble.sh "$@"
