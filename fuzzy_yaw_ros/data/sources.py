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
Where the trainer's samples come from: `--csv FILE` or recordings (bags), as parsed.

Options (cli/options.py) default to None so that --config values apply unless one is given
(defaults < config file < options).
"""

import sys
from typing import Any

from .limits import DEFAULT_MAX_MESSAGE_MIB, MIB
from ..errors import DataFileError

# The arguments that name sample inputs (cli.options.add_source_arguments adds them).
SAMPLE_INPUTS = ('bags', 'csv', 'config')
READ_LIMIT_KEY = 'max_message_mib'   # a --config key too, though not a RecordingConfig field


def max_message_bytes(args: Any) -> int:
    """Return --max-message-mib (else the --config file's, else the default) in bytes."""
    mib = getattr(args, 'max_message_mib', None)
    if mib is None and getattr(args, 'config', None):
        mib = _config_file(args).get(READ_LIMIT_KEY)
        if mib is not None and (isinstance(mib, bool) or not isinstance(mib, (int, float))
                                or not 0 < mib < float('inf')):
            raise DataFileError(f'{args.config}: {READ_LIMIT_KEY} must be a positive number '
                                f'of MiB, got {mib!r}')
    return int((DEFAULT_MAX_MESSAGE_MIB if mib is None else mib) * MIB)


def _config_file(args):
    from .recording import load_config_file
    return load_config_file(args.config, extra=(READ_LIMIT_KEY,))


def config_from_args(args: Any) -> Any:
    """Return RecordingConfig from defaults < --config FILE < explicit flags."""
    from .recording import CONFIG_FIELDS, recording_config
    values = {}
    if getattr(args, 'config', None):
        values.update(_config_file(args))
        values.pop(READ_LIMIT_KEY, None)   # max_message_bytes reads it
    for name in CONFIG_FIELDS:
        v = getattr(args, name, None)
        if v is not None and not (name == 'salvage' and v is False):
            values[name] = v
    return recording_config(values)


def load_recordings(args: Any, progress: Any = None) -> tuple[Any, Any]:
    """Return (Samples, summary) from the BAG arguments; prints the summary on stderr."""
    from .jobs import extract_recordings
    from .summary import format_summary
    config = config_from_args(args)
    samples, summary = extract_recordings(args.bags, config, max_message_bytes(args),
                                          getattr(args, 'jobs', None), progress)
    print(format_summary(summary), file=sys.stderr)
    return samples, summary


def load_samples(args: Any, require_labels: bool = True) -> Any:
    """Return samples from the arguments added by add_source_arguments."""
    if args.csv and args.bags:
        raise DataFileError('give either recordings (BAG ...) or --csv, not both')
    if args.csv:
        from .jobs import read_sample_files
        samples = read_sample_files(args.csv, require_labels=require_labels)
        if getattr(args, 'label_mode', None):  # a CSV does not say; the user does
            samples.label_mode = args.label_mode
        return samples
    if args.bags:
        return load_recordings(args)[0]
    raise DataFileError('no input: give recordings (BAG ...) or --csv SAMPLES.csv')
