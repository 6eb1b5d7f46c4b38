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

app.py builds the parser and runs the model commands (fit, evaluate, split, predict,
explain); data.py (simulate, info, extract), benchmark.py, fly.py with fly_live.py,
transfer.py, calibration.py and replay.py add theirs; options.py and argtypes.py are the
options and argument types they share. The library (core, data, eval, live, ros) parses
no arguments.
"""

from .app import build_parser, main

__all__ = ['build_parser', 'main']
