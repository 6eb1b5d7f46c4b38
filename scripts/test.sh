#!/usr/bin/env bash
# Set up and run the whole test suite (the README's test command; .ci/run calls it).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
source scripts/ros_env.sh
isolated .venv/bin/python -u -m pytest "$@"
