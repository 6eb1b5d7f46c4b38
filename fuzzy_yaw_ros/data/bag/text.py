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

"""One-line descriptions of the problems met while reading."""


def one_line(exc: BaseException | str) -> str:
    """Return an exception's text on one line (no class name: users read it)."""
    return ' '.join(str(exc).split()) or 'unreadable data'


def lost_text(read: int, expected: int, indexed: bool) -> str:
    """
    Say how many messages a salvage lost: 'about N of the M indexed messages lost'.

    indexed: whether `expected` comes from an index that survived (metadata.yaml,
    the MCAP summary); a truncated bare file has none, then the loss is unknown.
    """
    if not indexed:
        return 'how many were lost is unknown (no index survived to count them)'
    return f'about {max(expected - read, 0)} of the {expected} indexed messages lost'
