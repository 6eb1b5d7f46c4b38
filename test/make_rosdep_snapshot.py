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
Write test/rosdep_snapshot.txt from a ros/rosdistro checkout: the keys rosdep resolves on noble.

    python test/make_rosdep_snapshot.py ROSDISTRO_CHECKOUT test/rosdep_snapshot.txt

One line per key: "key apt|pip packages" for rosdep/base.yaml and rosdep/python.yaml keys with a
rule for Ubuntu 24.04 (noble), "key ros-jazzy" for the packages jazzy/distribution.yaml releases.
"""

import subprocess
import sys

import yaml


def _show(checkout, path):
    text = subprocess.run(['git', '-C', checkout, 'show', 'HEAD:' + path], capture_output=True,
                          text=True, check=True).stdout
    return yaml.safe_load(text)


def _packages(rule, installer):
    value = rule[installer]
    if isinstance(value, dict):
        value = value.get('packages', [])
    return f"{'pip' if installer == 'pip' else 'apt'} {' '.join(value or [])}" if value else None


def noble(rule):
    """Say what a rosdep rule installs on Ubuntu noble: 'apt <packages>', 'pip <packages>'."""
    ubuntu = rule.get('ubuntu') if isinstance(rule, dict) else None
    if isinstance(ubuntu, list):
        return 'apt ' + ' '.join(ubuntu) if ubuntu else None
    if not isinstance(ubuntu, dict):
        return None
    for installer in ('pip', 'apt'):
        if installer in ubuntu:
            return _packages(ubuntu, installer)
    release = ubuntu.get('noble', ubuntu.get('*'))
    if isinstance(release, list):
        return 'apt ' + ' '.join(release) if release else None
    if isinstance(release, dict):
        for installer in ('pip', 'apt'):
            if installer in release:
                return _packages(release, installer)
    return None


def main(checkout, out):
    """Write the snapshot of `checkout` to `out`."""
    sha = subprocess.run(['git', '-C', checkout, 'rev-parse', 'HEAD'], capture_output=True,
                         text=True, check=True).stdout.strip()
    keys = {}
    for path in ('rosdep/base.yaml', 'rosdep/python.yaml'):
        for key, rule in _show(checkout, path).items():
            how = noble(rule)
            if how:
                keys[key] = how
    packages = set()
    for repo, entry in _show(checkout, 'jazzy/distribution.yaml')['repositories'].items():
        release = entry.get('release') or {}
        if release:
            packages.update(release.get('packages', [repo]))
    with open(out, 'w') as handle:
        handle.write(
            '# rosdep keys as `rosdep resolve` sees them on Ubuntu 24.04 (noble) with ROS 2 '
            f'Jazzy,\n# from ros/rosdistro {sha}:\n# rosdep/base.yaml and rosdep/python.yaml '
            'keys that resolve on noble ("key apt|pip packages"),\n# then jazzy/distribution.yaml '
            'release packages ("key ros-jazzy").\n# Made by `python test/make_rosdep_snapshot.py '
            'ROSDISTRO_CHECKOUT test/rosdep_snapshot.txt`.\n')
        handle.writelines(f'{key} {keys[key]}\n' for key in sorted(keys))
        handle.writelines(f'{p} ros-jazzy\n' for p in sorted(packages))


if __name__ == '__main__':
    main(*sys.argv[1:3])
