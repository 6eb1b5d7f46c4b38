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

"""sqlite3 storage: one ``WHERE topic_id IN (...) ORDER BY timestamp`` query per file."""

from collections.abc import Collection, Iterator

from . import rosbags_adapter as rosbags, sqlite_scan
from .records import Record
from .storage import RosbagsStorage


class Sqlite3Storage(RosbagsStorage):
    """sqlite3 files rosbags opened (split bags: one file after the other)."""

    storage_id = 'sqlite3'

    def first_message(self) -> bytes | None:
        """Return the first message's bytes, or None."""
        cons = rosbags.sqlite_connections(self.reader)
        row = cons[0].execute('SELECT data FROM messages LIMIT 1').fetchone() if cons else None
        return row[0] if row else None

    def record_batches(self, topics: Collection[str]) -> Iterator[list[Record]]:
        """Yield the records of `topics`, file after file; rows of other topics are never read."""
        sqlite = rosbags.sqlite_connections(self.reader)
        if sqlite is None:
            yield from super().record_batches(topics)
            return
        unzip = self.inflater()
        for con in sqlite:
            yield from sqlite_scan.sqlite_batches(con, topics, unzip)

    def quirks(self) -> list[str]:
        """Describe rows of unknown topics or with text timestamps (one pass per file)."""
        notes: list[str] = []
        for con in rosbags.sqlite_connections(self.reader) or []:
            notes += sqlite_scan.quirks(con)
        return notes
