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

"""ament_python package setup: works under `colcon build` and under plain pip."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'fuzzy_yaw_ros'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=[PACKAGE, PACKAGE + '.*']),
    # The vision_msgs definitions the bag reader brings for bags that lack them.
    # py.typed: the package's annotations are for type checkers of code that uses it.
    package_data={PACKAGE: ['data/msg/*.msg', 'py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/params', glob('params/*')),
        ('share/' + PACKAGE + '/launch', glob('launch/*.launch.py')),
        # ros2 run looks in lib/<package>/; pip puts console scripts in bin/ only. Not
        # redundant: colcon's install_scripts writes the same file, but a pip install
        # (test_pip_install_puts_an_executable_in_lib) has only this one.
        ('lib/' + PACKAGE, ['scripts/yaw_node', 'scripts/yaw_lifecycle_node']),
    ],
    install_requires=['setuptools', 'numpy'],
    extras_require={
        'eval': ['scikit-learn', 'matplotlib'],
    },
    zip_safe=True,
    maintainer='Fuzzyyawros maintainers',
    maintainer_email='maintainers@users.noreply.fuzzyyawros.example',
    description='Interpretable fuzzy yaw correction from bounding boxes (ROS 2 Jazzy).',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'fuzzy-yaw = fuzzy_yaw_ros.entry:fuzzy_yaw',
            'yaw_node = fuzzy_yaw_ros.entry:yaw_node',
            'yaw_lifecycle_node = fuzzy_yaw_ros.entry:yaw_lifecycle_node',
        ],
    },
)
