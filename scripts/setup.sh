#!/usr/bin/env bash
# Set up .venv for fuzzy_yaw_ros on a fresh machine: Python 3.11, pinned versions
# from constraints.txt, the package installed editable. Idempotent and quick
# when nothing changed. With ROS Jazzy from apt (/opt/ros/jazzy), the venv sees
# the system's ROS, numpy and OpenCV (rosdep's python3-numpy, python3-opencv) and
# uses the Python that ROS was built for (3.12 on Ubuntu 24.04); no ROS wheels, numpy
# or OpenCV are installed over them. FUZZY_YAW_SETUP_DRY_RUN=1 says what it would do.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${VENV:-.venv}
ROS_PREFIX=${FUZZY_YAW_ROS_PREFIX:-/opt/ros/jazzy}
py_want=3.11 why="the ROS 2 Jazzy wheels are cp311"
if [ -d "$ROS_PREFIX" ]; then
  for d in "$ROS_PREFIX"/lib/python3.*/site-packages; do
    [ -d "$d" ] && py_want=$(basename "$(dirname "$d")") && py_want=${py_want#python}
  done
  why="ROS 2 Jazzy in $ROS_PREFIX is built for it"
fi
PY=${PYTHON:-}
if [ -z "$PY" ]; then
  for c in "python$py_want" python3; do
    if command -v "$c" >/dev/null && "$c" -c "import sys; sys.exit(sys.version_info[:2] != tuple(map(int, '$py_want'.split('.'))))"; then
      PY=$c; break
    fi
  done
fi
[ -n "$PY" ] || { echo "setup: need Python $py_want ($why)" >&2; exit 1; }

reqs=(requirements/base.txt requirements/eval.txt requirements/test.txt)
venv_flags=()
if [ -d "$ROS_PREFIX" ]; then
  echo "setup: ROS 2 Jazzy found in $ROS_PREFIX: using it, its Python $py_want, numpy and OpenCV" >&2
  venv_flags+=(--system-site-packages)
  mkdir -p "$VENV"
  grep -vE '^(numpy|opencv-python-headless)\b' requirements/base.txt > "$VENV/base-noros.txt"
  reqs[0]=$VENV/base-noros.txt
else
  reqs+=(requirements/ros.txt requirements/ros-build.txt)
fi
stamp="$VENV/.fuzzy_yaw_setup"
# The editable install puts the executables in lib/fuzzy_yaw_ros/, where `ros2 run` looks;
# links in bin/ put them on PATH too, once the venv is activated.
link_executables() {
  for exe in "$VENV"/lib/fuzzy_yaw_ros/*; do
    [ -x "$exe" ] && ln -sfn "../lib/fuzzy_yaw_ros/$(basename "$exe")" "$VENV/bin/$(basename "$exe")"
  done
  return 0
}
want=$(cat "${reqs[@]}" constraints.txt setup.py | sha256sum | cut -d' ' -f1)
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ] && [ -x "$VENV/bin/python" ]; then
  link_executables
  exit 0
fi
args=()
for r in "${reqs[@]}"; do args+=(-r "$r"); done
if [ -d "$ROS_PREFIX" ]; then
  grep -vE '^(ros-|numpy==|opencv-python-headless==)' constraints.txt > "$VENV/constraints-noros.txt"
  cons="$VENV/constraints-noros.txt"
else
  cons=constraints.txt
fi
if [ "${FUZZY_YAW_SETUP_DRY_RUN:-0}" = 1 ]; then
  echo "setup: would make $VENV with $PY (${venv_flags[*]:-no system site}) and pip install" \
    "-c $cons ${args[*]}: $(cat "${reqs[@]}" | grep -vE '^\s*(#|$)' | sed 's/ *#.*//' | tr '\n' ' ')"
  exit 0
fi
# Progress on stderr: scripts/demo.sh's stdout is the demo's output alone.
echo "setup: installing the pinned packages into $VENV (first use, or the requirements" \
  "changed: 1.5 to 4.5 minutes, quiet until done)" >&2
[ -x "$VENV/bin/python" ] || "$PY" -m venv "${venv_flags[@]}" "$VENV"
"$VENV/bin/python" -m pip install -q --disable-pip-version-check -c "$cons" "${args[@]}"
"$VENV/bin/python" -m pip install -q --disable-pip-version-check --no-deps -e .
link_executables
echo "$want" > "$stamp"
echo "setup: $VENV ready" >&2
