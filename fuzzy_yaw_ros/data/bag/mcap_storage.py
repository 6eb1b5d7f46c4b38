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

"""MCAP storage: read through the chunk index, only the chunks that hold a wanted channel."""

from collections.abc import Collection, Iterator

from . import rosbags_adapter as rosbags
from .mcap_scan import scan_mcap_batches, scan_mcap_indexed
from .records import Record
from .storage import batched, inflated, RosbagsStorage


class McapStorage(RosbagsStorage):
    """MCAP files rosbags opened (split bags: one file after the other)."""

    storage_id = 'mcap'

    def first_message(self) -> bytes | None:
        """Return the first message's bytes, or None."""
        for batch in scan_mcap_batches(self.path, None, stop_on_error=True, errors=[]):
            return batch[0][2]
        return None

    @property
    def compression(self) -> str:
        """Name the compression; chunk compression too: 'none (MCAP chunks: zstd)'."""
        name = super().compression
        if name == 'none':
            chunks = self._chunk_compression()
            if chunks:
                return f'none (MCAP chunks: {chunks})'
        return name

    def _chunk_compression(self):
        """Name the chunk compression of the MCAP files ('zstd', 'lz4') from their summaries."""
        from mcap.reader import make_reader
        files = [self.path] if self.path.is_file() else sorted(self.path.glob('*.mcap'))
        kinds = set()
        for file in files:
            try:
                with open(file, 'rb') as handle:
                    summary = make_reader(handle).get_summary()
            except Exception:  # a damaged summary: say nothing rather than guess
                return ''
            if summary is not None:
                kinds.update(c.compression for c in summary.chunk_indexes if c.compression)
        return ', '.join(sorted(kinds))

    def record_batches(self, topics: Collection[str]) -> Iterator[list[Record]]:
        """
        Yield the records of `topics`, file after file, a chunk at a time.

        Through each file's chunk index when its chunks do not overlap in time
        (rosbag2 writes them so): chunks without a wanted channel are skipped
        unread. Overlapping chunks: rosbags' reader merges them.
        """
        indexes = rosbags.mcap_chunk_indexes(self.reader)
        if indexes is None:
            yield from super().record_batches(topics)
            return
        want = set(topics)
        unzip = self.inflater()
        for path, channels, chunks in indexes:
            wanted = {cid: topic for cid, topic in channels.items() if topic in want}
            if not wanted:
                continue
            for batch in scan_mcap_indexed(path, wanted, chunks, self.max_message_bytes):
                if unzip:  # message by message: a bad one ends the batch there
                    yield from batched(inflated(batch, unzip), len(batch))
                else:
                    yield batch
