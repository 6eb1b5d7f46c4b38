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

"""extract_samples: recordings -> one Samples with provenance, and the extraction summary."""

from collections import Counter
from collections.abc import Callable, Iterable
import os
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .config import config_dict, RecordingConfig
from .extraction import Extraction
from .rows import BOX, CAMERA, SIZE, YAW
from .streams import NS
from .topics import resolve_topics
from ..bag import decoder_for, open_bag, same_layout
from ..cameras import join_cameras
from ..csv_io import Samples
from ..limits import DEFAULT_MAX_MESSAGE_BYTES
from ..summary import ExtractionSummary
from ...core import conventions
from ...errors import BagReadError, DataFileError
from ...progress import terminal_progress


def _extract_one(path, config, progress, max_message_bytes):
    """Return the extraction of one recording, its summary and its fingerprint (data.digest)."""
    with open_bag(path, salvage=config.salvage, max_message_bytes=max_message_bytes) as bag:
        roles = resolve_topics(bag, config)
        topic_list = [t for t, _ in roles.values()]
        store, notes = bag.typestore_for(topic_list)
        decoders = {t: decoder_for(store, m) for t, m in roles.values()}
        expected = sum(t.count for t in bag.topics() if t.name in topic_list)
        result = Extraction(path, config, roles, decoders,
                            fast_layout={t: same_layout(store, m) for t, m in roles.values()})
        bar = progress(total=expected or None, desc=Path(path).name, unit='msg') \
            if progress else None
        try:
            result.run(bag.record_batches(topic_list), bar)
        except BagReadError as exc:
            if not config.salvage:
                raise DataFileError(f'{exc} (after {result.n_messages} messages; use --salvage '
                                    f'to keep the readable part)') from None
            result.read_error = str(exc)
        finally:
            if bar is not None:
                bar.close()
        result.read_error = bag.salvage_loss() or result.read_error
        result.finish()
        result.cams.mount_pitch()
        result.finish_platform()
        summary = result.summary(expected, notes + bag.notes + result.cams.mount_notes, bag)
        fingerprint = bag.fingerprint.hexdigest()
    return result, summary, fingerprint


def extract_samples(bag_paths: Iterable[str | os.PathLike], config: RecordingConfig | None = None,
                    progress: Callable[..., Any] | Literal[False] | None = None,
                    max_message_bytes: int = DEFAULT_MAX_MESSAGE_BYTES,
                    ) -> tuple[Samples, ExtractionSummary]:
    """
    Return (Samples, ExtractionSummary) from recordings; DataFileError when nothing usable.

    progress: None = a tqdm bar when stderr is a terminal, False = none, or a
    factory called like tqdm(total=..., desc=..., unit=...). max_message_bytes:
    how far a compressed message may inflate (data.limits).
    Samples gain `.provenance` (bags, topics, settings, counts) and
    `.stamp_ns` (int64 detection header stamps, for matching replayed outputs).
    """
    config = (config or RecordingConfig()).validate()
    if not bag_paths:
        raise DataFileError('no recordings given')
    if progress is None:
        progress = terminal_progress()
    elif progress is False:
        progress = None
    parts, summaries, fingerprints = [], [], {}
    for path in bag_paths:
        part, summary, fingerprints[str(path)] = _extract_one(path, config, progress,
                                                              max_message_bytes)
        if not len(part.rows):
            raise DataFileError(f'{path}: {summary.no_samples_reason}')
        parts.append(part)
        summaries.append(summary)

    def joined(name):  # one recording: no copy
        arrays = [getattr(p, name) for p in parts]
        return arrays[0] if len(arrays) == 1 else np.concatenate(arrays)

    rows, feats, stamp_ns = joined('rows'), joined('features'), joined('stamp_ns')
    cameras, camera_index = join_cameras((p.cams.cameras, p.rows[:, CAMERA]) for p in parts)
    samples = Samples(features=feats, yaw_deg=rows[:, YAW], boxes=rows[:, BOX],
                      image_size=rows[:, SIZE], stamp=stamp_ns / NS,
                      source=', '.join(map(str, bag_paths)), cameras=cameras,
                      camera_index=camera_index, platform=joined('platform'))
    summary = ExtractionSummary(
        bags=summaries, used=int(len(samples)),
        detection_frames=sum(s.detection_frames for s in summaries),
        dropped=dict(sum((Counter(s.dropped) for s in summaries), Counter())),
        config=config_dict(config))
    samples.stamp_ns = stamp_ns
    samples.label_mode = config.label_mode
    samples.provenance = {
        'recordings': [str(p) for p in bag_paths],
        # Of the bytes read (data.digest.RecordingFingerprint): no second pass over the files.
        'recordings_fingerprint': fingerprints,
        'recording_config': config_dict(config),
        'label_convention': conventions.TEXT[config.label_mode],
        'recording_counts': {s.bag: {'detection_frames': s.detection_frames,
                                     'used': s.used, 'dropped': s.dropped}
                             for s in summaries},
    }
    return samples, summary
