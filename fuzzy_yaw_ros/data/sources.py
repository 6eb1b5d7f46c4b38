"""Where the trainer's samples come from: `--csv FILE` or recordings (bags).

Every subcommand that takes samples (fit, evaluate, extract, benchmark) uses
these two functions, so the flags and their meaning are the same everywhere.
"""

from ..errors import DataFileError
from .csv_io import read_samples_csv


def add_source_arguments(parser):
    """Positional BAG arguments or --csv, plus the recording options."""
    parser.add_argument('bags', nargs='*', metavar='BAG',
                        help='rosbag2 directories (sqlite3 or MCAP) or .mcap files')
    parser.add_argument('--csv', metavar='SAMPLES.csv',
                        help='a samples CSV (DESIGN.md section 4) instead of recordings')


def load_samples(args, require_labels=True):
    """Samples from the arguments added by add_source_arguments."""
    if args.csv and args.bags:
        raise DataFileError('give either recordings (BAG ...) or --csv, not both')
    if args.csv:
        return read_samples_csv(args.csv, require_labels=require_labels)
    if args.bags:
        raise DataFileError('reading recordings is not available in this build')
    raise DataFileError('no input: give recordings (BAG ...) or --csv SAMPLES.csv')
