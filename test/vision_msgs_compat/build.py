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
Build a test-only interface package with colcon, cached: vision_msgs 4.x by default.

vision_msgs (and yolo_msgs, test/yolo_msgs_compat, and tf2_msgs, test/tf2_msgs_compat)
are not on PyPI, so the tests build stand-ins from the PyPI ament/rosidl wheels (the
cmake files they ship name the wheel builder's Python include paths, rewritten here to
the venv's). The result lives in <repo>/.cache/<package>/<hash>/install, keyed by a
hash of the package inputs, and is reused until an input changes.

Usage (CI runs this before pytest; the test fixtures call ensure_built()):

    .venv/bin/python test/vision_msgs_compat/build.py [--env-file FILE] [--source DIR]

prints `export NAME=VALUE` lines (or writes them to FILE) that put the
install on PYTHONPATH, AMENT_PREFIX_PATH and LD_LIBRARY_PATH.

The wheels' CMake export files carry their build machine's include paths
(/opt/python/cp311-cp311/...); fix_wheel_cmake_paths() rewrites them to this
interpreter's and numpy's include dirs. It is idempotent and changes nothing
but those two path strings.
"""

import argparse
import fcntl
import hashlib
import os
from pathlib import Path
import shutil
import subprocess
import sys
import sysconfig
import tempfile

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
YOLO_MSGS = REPO / 'test' / 'yolo_msgs_compat'
TF2_MSGS = REPO / 'test' / 'tf2_msgs_compat'
INPUTS = ('package.xml', 'CMakeLists.txt')
DONE_MARKER = '.complete'
WHEEL_PYTHON_INCLUDE = '/opt/python/cp311-cp311/include/python3.11'
WHEEL_NUMPY_INCLUDE = '/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include'


class BuildError(RuntimeError):
    """colcon could not build the package (the log is in the message)."""


def package_name(source=HERE):
    """Return the <name> in the interface package's package.xml."""
    import xml.etree.ElementTree as ET
    return ET.parse(source / 'package.xml').getroot().findtext('name')


def cache_dir(source=HERE):
    """<repo>/.cache/<package>, or under FUZZY_YAW_CACHE_DIR (colcon test: the build dir)."""
    return Path(os.environ.get('FUZZY_YAW_CACHE_DIR', REPO / '.cache')) / package_name(source)


def input_hash(source=HERE):
    """Hash of everything that changes the build: msg files, CMake, package.xml."""
    h = hashlib.sha256()
    files = [source / name for name in INPUTS] + sorted((source / 'msg').glob('*.msg'))
    for path in files:
        h.update(path.name.encode() + b'\0' + path.read_bytes() + b'\0')
    h.update(sys.version.encode())
    return h.hexdigest()[:16]


def fix_wheel_cmake_paths(prefix=sys.prefix):
    """Point the wheels' CMake exports at this Python's include dirs; return files changed."""
    import numpy
    replacements = {
        WHEEL_NUMPY_INCLUDE: numpy.get_include(),
        WHEEL_PYTHON_INCLUDE: sysconfig.get_paths()['include'],
    }
    changed = []
    for path in Path(prefix, 'share').rglob('*.cmake'):
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError):
            continue
        if '/opt/python/cp311-cp311' not in text:
            continue
        new = text
        for old, repl in replacements.items():  # numpy first: it contains the other's prefix
            new = new.replace(old, repl)
        if new != text:
            tmp = path.with_name(path.name + '.fuzzy-yaw-tmp')
            tmp.write_text(new)
            os.replace(tmp, path)
            changed.append(path)
    return changed


def install_dir(source=HERE):
    return cache_dir(source) / input_hash(source) / 'install'


def ensure_built(verbose=False, source=HERE):
    """Return the install dir, building it first if the cache lacks it."""
    target = install_dir(source)
    if (target / DONE_MARKER).exists():
        return target
    cache = cache_dir(source)
    cache.mkdir(parents=True, exist_ok=True)
    with open(cache / '.lock', 'w') as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # one builder at a time; others wait and reuse
        if (target / DONE_MARKER).exists():
            return target
        fix_wheel_cmake_paths()
        _build(target, verbose, source)
    return target


def _build(target, verbose, source):
    work = Path(tempfile.mkdtemp(prefix='build-', dir=cache_dir(source)))
    env = dict(os.environ)
    prefix = sys.prefix
    for var in ('AMENT_PREFIX_PATH', 'CMAKE_PREFIX_PATH'):
        env[var] = prefix
    env['PATH'] = os.pathsep.join([str(Path(sys.executable).parent), env.get('PATH', '')])
    env['PYTHON_EXECUTABLE'] = sys.executable
    colcon = Path(sys.executable).with_name('colcon')
    cmd = [str(colcon), 'build', '--merge-install',
           '--base-paths', str(source),
           '--build-base', str(work / 'build'),
           '--install-base', str(work / 'install'),
           '--event-handlers', 'console_direct-' if not verbose else 'console_direct+',
           '--cmake-args', f'-DPython3_EXECUTABLE={sys.executable}',
           '-DBUILD_TESTING=OFF']
    proc = subprocess.run(cmd, cwd=work, env=env, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True)
    if proc.returncode != 0:
        log = proc.stdout[-6000:]
        shutil.rmtree(work, ignore_errors=True)
        raise BuildError(f'colcon build of {source} failed (exit {proc.returncode}):\n{log}')
    (work / 'install' / DONE_MARKER).write_text(input_hash(source) + '\n')
    if target.parent.exists():
        shutil.rmtree(target.parent)
    target.parent.mkdir(parents=True)
    os.replace(work / 'install', target)
    shutil.rmtree(work, ignore_errors=True)


def runtime_env(install, base=None):
    """Environment variables that make the built package importable and loadable."""
    base = os.environ if base is None else base
    pyver = f'python{sys.version_info.major}.{sys.version_info.minor}'
    site = install / 'lib' / pyver / 'site-packages'

    def prepend(var, value):
        old = [p for p in base.get(var, '').split(os.pathsep) if p and p != str(value)]
        return os.pathsep.join([str(value)] + old)

    return {
        'PYTHONPATH': prepend('PYTHONPATH', site),
        'AMENT_PREFIX_PATH': prepend('AMENT_PREFIX_PATH', install),
        'LD_LIBRARY_PATH': prepend('LD_LIBRARY_PATH', install / 'lib'),
    }


def activate(install, package='vision_msgs'):
    """
    Make the built package usable in this already-running process.

    Python finds it through sys.path; rosidl's typesupport lookup reads
    LD_LIBRARY_PATH at call time; the C libraries the Python extension links
    against are loaded by full path first, so the dynamic loader (whose search
    path was fixed at process start) already has them.
    """
    import ctypes
    env = runtime_env(install)
    os.environ.update(env)
    site = env['PYTHONPATH'].split(os.pathsep)[0]
    if site not in sys.path:
        sys.path.insert(0, site)
    for name in ('generator_c', 'typesupport_c', 'typesupport_cpp', 'typesupport_fastrtps_c',
                 'typesupport_introspection_c', 'generator_py'):
        ctypes.CDLL(str(install / 'lib' / f'lib{package}__rosidl_{name}.so'),
                    mode=ctypes.RTLD_GLOBAL)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--env-file', help='write the export lines to this file')
    parser.add_argument('--verbose', action='store_true', help='show the colcon output')
    parser.add_argument('--source', type=Path, default=HERE,
                        help='interface package directory (default: the vision_msgs one)')
    args = parser.parse_args(argv)
    try:
        install = ensure_built(args.verbose, args.source.resolve())
    except BuildError as exc:
        print(f'{args.source.name}: error: {exc}', file=sys.stderr)
        return 1
    env = runtime_env(install, base={})
    lines = ''.join(f'export {k}="{v}${{{k}:+:${k}}}"\n' for k, v in env.items())
    if args.env_file:
        Path(args.env_file).write_text(lines)
    else:
        sys.stdout.write(lines)
    print(f'{args.source.name}: {install}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
