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

"""Many recordings or CSVs as one (extract -j N, --csv A B): exactly what one call would give."""

from collections import Counter
from collections.abc import Callable, Sequence
import os
from pathlib import Path
from typing import Any, Literal, TYPE_CHECKING

import numpy as np

from .cameras import join_cameras
from .csv_io import read_samples_csv, Samples, samples_csv_text
from .recording import extract_samples
from .summary import ExtractionSummary
from .typestore import default_typestore
from ..core.airframe import unknown_platform
from ..errors import DataFileError
from ..parallel import run_tasks

if TYPE_CHECKING:
    from .recording import RecordingConfig

# extract_samples' progress: a progress-bar factory, False for none, None for the default
Progress = Callable[..., Any] | Literal[False] | None


def extract_one(path: str | os.PathLike, config: 'RecordingConfig | None',
                max_message_bytes: int) -> tuple[Samples, ExtractionSummary]:
    """Return extract_samples of one recording, without a progress bar (a worker's task)."""
    return extract_samples([path], config, progress=False, max_message_bytes=max_message_bytes)


def extract_recordings(paths: Sequence, config: 'RecordingConfig | None',
                       max_message_bytes: int, jobs: int | None,
                       progress: Progress = None) -> tuple[Samples, ExtractionSummary]:
    """
    Return extract_samples(paths, ...), the recordings read in up to `jobs` processes.

    jobs 1 (or one recording): extract_samples itself, with its progress bars.
    """
    if jobs == 1 or len(paths) < 2:
        return extract_samples(paths, config, progress=progress,
                               max_message_bytes=max_message_bytes)
    parts = extract_each(paths, config, max_message_bytes, jobs)
    return join_samples([s for s, _ in parts]), join_summaries([m for _, m in parts])


def extract_one_csv(path: str | os.PathLike, config: 'RecordingConfig | None',
                    max_message_bytes: int) -> tuple[str, ExtractionSummary]:
    """Return extract_one's samples as their CSV text, and its summary (a worker's task)."""
    samples, summary = extract_one(path, config, max_message_bytes)
    return samples_csv_text(samples), summary


def extract_each(paths: Sequence, config: 'RecordingConfig | None', max_message_bytes: int,
                 jobs: int | None, progress: Progress = None,
                 as_csv: bool = False) -> list[tuple[Any, ExtractionSummary]]:
    """
    Return [extract_samples([path]) for each path], in up to `jobs` processes.

    This process extracts recordings too, beside jobs - 1 workers, the biggest first
    (parallel.iter_tasks with a cost: docs/performance.md, many recordings), forked
    where safe once this process has built the typestore (parallel.forking). as_csv:
    each recording's samples come as their CSV text, formatted by the process that
    extracted them, so that the writer of the files only writes bytes.
    """
    if jobs == 1 or len(paths) < 2:
        parts = [extract_samples([p], config, progress=progress,
                                 max_message_bytes=max_message_bytes) for p in paths]
        return [(samples_csv_text(s), m) for s, m in parts] if as_csv else parts
    return run_tasks(extract_one_csv if as_csv else extract_one,
                     [(p, config, max_message_bytes) for p in paths], jobs,
                     cost=[recording_bytes(p) for p in paths], warm=default_typestore)


def recording_bytes(path: str | os.PathLike) -> int:
    """Return the bytes of a recording's files (0 where there is nothing to measure)."""
    path = Path(path)
    try:
        if path.is_dir():
            return sum(f.stat().st_size for f in path.iterdir() if f.is_file())
        return path.stat().st_size
    except OSError:  # missing or unreadable: extracting it says what is wrong
        return 0


def csv_names(paths: Sequence) -> list[str]:
    """
    Name each recording's CSV in an --out-dir: its directory or file name, '.csv' for the suffix.

    Two recordings of one name (day1/s and day2/s) are refused: name them apart.
    """
    names: list[str] = []
    seen: dict[str, str] = {}
    for p in paths:
        path = Path(p)
        stem = path.name if path.is_dir() else path.stem
        name = f'{stem or "recording"}.csv'
        if name in seen:
            raise DataFileError(f'--out-dir: {seen[name]} and {p} would both be written to '
                                f'{name}; give recordings of distinct names (or run them '
                                f'one --out-dir each)')
        seen[name] = str(p)
        names.append(name)
    return names


def join_summaries(summaries: Sequence[ExtractionSummary]) -> ExtractionSummary:
    """Return the summary of one extraction over the recordings of all of `summaries`."""
    bags = [b for s in summaries for b in s.bags]
    return ExtractionSummary(
        bags=bags, used=sum(s.used for s in summaries),
        detection_frames=sum(b.detection_frames for b in bags),
        dropped=dict(sum((Counter(b.dropped) for b in bags), Counter())),
        config=summaries[0].config)


def join_samples(parts: Sequence[Samples]) -> Samples:
    """
    Return the samples of `parts` one after the other, as one Samples.

    Equal cameras share one index (the first part's order first), as one
    extraction over several recordings numbers them; provenance lists and
    dicts are joined in order. One part is returned as it is.
    """
    if len(parts) == 1:
        return parts[0]
    modes = {p.label_mode for p in parts}
    if len(modes) > 1:
        raise DataFileError('the sample files have labels of different conventions: '
                            + ', '.join(sorted(modes)))

    def joined(name):
        arrays = [getattr(p, name) for p in parts]
        return None if any(a is None for a in arrays) else np.concatenate(arrays)

    cameras, camera_index = join_cameras(
        (p.cameras or (), p.camera_index if p.cameras is not None else np.full(len(p), -1))
        for p in parts)
    samples = Samples(features=joined('features'), yaw_deg=joined('yaw_deg'),
                      boxes=joined('boxes'), image_size=joined('image_size'),
                      stamp=joined('stamp'), source=', '.join(p.source for p in parts),
                      cameras=cameras, camera_index=camera_index,
                      label_mode=parts[0].label_mode, platform=_joined_platform(parts))
    samples.stamp_ns = joined('stamp_ns')
    rows = [p.rows for p in parts]
    if all(r is not None for r in rows) and \
            all(p.fieldnames == parts[0].fieldnames for p in parts):
        samples.rows = [r for part_rows in rows if part_rows is not None for r in part_rows]
        samples.fieldnames = parts[0].fieldnames
    samples.provenance = _joined_provenance([p.provenance for p in parts])
    return samples


def _joined_platform(parts):
    """Return the parts' platform columns in order (unknown where a part has none)."""
    if all(p.platform is None for p in parts):
        return None
    return np.concatenate([unknown_platform(len(p)) if p.platform is None else p.platform
                           for p in parts])


def _joined_provenance(provenances):
    """Join lists and merge dicts in order; any other value: the first part's."""
    if any(p is None for p in provenances):
        return None
    out = {}
    for prov in provenances:
        for key, value in prov.items():
            if key not in out:
                out[key] = list(value) if isinstance(value, list) else \
                    dict(value) if isinstance(value, dict) else value
            elif isinstance(value, list):
                out[key] += value
            elif isinstance(value, dict):
                out[key].update(value)
    return out


def read_sample_files(paths: Sequence, require_labels: bool = True) -> Samples:
    """Read one or several samples CSVs as one Samples (the rows one file after the other)."""
    return join_samples([read_samples_csv(p, require_labels=require_labels) for p in paths])
