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

"""Read limits for recordings (no heavy imports: the command-line parser uses them)."""

MIB = 1 << 20
# The most a MESSAGE-compressed message may inflate to (--max-message-mib); an
# MCAP chunk may hold twice that, and never more than it declares.
DEFAULT_MAX_MESSAGE_MIB = 64
DEFAULT_MAX_MESSAGE_BYTES = DEFAULT_MAX_MESSAGE_MIB * MIB


def chunk_limit(max_message_bytes: int) -> int:
    """
    Return the largest MCAP chunk (uncompressed) accepted: twice the message limit.

    rosbag2 closes a chunk once it passes its chunk size (768 KiB by default),
    so a chunk holds at most that plus one message.
    """
    return 2 * max_message_bytes
