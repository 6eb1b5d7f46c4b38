"""`fuzzy-yaw info BAG` and `fuzzy-yaw extract BAG ... --out SAMPLES.csv`."""

import json

from ..argtypes import paths
from .sources import SAMPLE_INPUTS, add_source_arguments


def register(subparsers):
    p = subparsers.add_parser('info', help="a recording's topics, types, counts and time range")
    p.add_argument('bags', nargs='+', metavar='BAG',
                   help='rosbag2 directories (sqlite3 or MCAP) or .mcap files')
    p.set_defaults(func=cmd_info)

    p = subparsers.add_parser(
        'extract', help='labelled samples CSV from recordings (detections + motion capture)')
    add_source_arguments(p, csv=False)
    p.add_argument('--out', required=True, metavar='SAMPLES.csv',
                   help='output samples CSV (docs/conventions.md), written atomically')
    p.add_argument('--summary-json', metavar='SUMMARY.json',
                   help='also write the extraction summary (counts, stamps) as JSON')
    p.set_defaults(func=cmd_extract, **paths(inputs=SAMPLE_INPUTS, outputs=('out', 'summary_json')))


def cmd_info(args):
    from .bag import scan_topics
    from ..progress import terminal_progress
    from .recording import format_stamp_ns
    for i, path in enumerate(args.bags):
        desc, infos, stats = scan_topics(path, progress=terminal_progress())
        if i:
            print()
        starts = [s[1] for s in stats.values() if s[1] is not None]
        ends = [s[2] for s in stats.values() if s[2] is not None]
        total = sum(s[0] for s in stats.values())
        span = (f'{format_stamp_ns(min(starts))}..{format_stamp_ns(max(ends))} s '
                f'({(max(ends) - min(starts)) / 1e9:.3f}'
                f' s)') if starts else 'empty'
        print(f'{desc["path"]}: {desc["storage"]}, {desc["files"]} file(s), compression '
              f'{desc["compression"]}, {len(infos)} topics, {total} messages, time {span}')
        width = max([len(t.name) for t in infos] + [5])
        twidth = max([len(t.msgtype) for t in infos] + [4])
        print(f'  {"topic":<{width}}  {"type":<{twidth}}  {"count":>7}  '
              f'{"first (s)":>20}  {"last (s)":>20}  definition')
        for t in infos:
            n, first, last = stats[t.name]
            print(f'  {t.name:<{width}}  {t.msgtype:<{twidth}}  {n:>7}  '
                  f'{format_stamp_ns(first):>20}  {format_stamp_ns(last):>20}  {t.definition}')


def cmd_extract(args):
    from ..atomic import atomic_write_text
    from .csv_io import write_samples_csv
    from ..progress import terminal_progress
    from .sources import load_recordings
    from ..atomic import all_or_none
    samples, summary = load_recordings(args, progress=terminal_progress())
    with all_or_none():
        write_samples_csv(args.out, samples)
        if args.summary_json:
            atomic_write_text(args.summary_json, json.dumps(summary, indent=2) + '\n')
    print(f'{len(samples)} samples from {len(args.bags)} recording(s) -> {args.out}')
