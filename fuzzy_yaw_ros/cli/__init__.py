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
The `fuzzy-yaw` command line: every subcommand's options live in this package.

app.py builds the parser; data, benchmark, fly (with fly_live), transfer, calibration and
replay add their commands; options and argtypes are shared. The library parses no arguments.
"""

from .app import build_parser, main

__all__ = ['build_parser', 'main']
