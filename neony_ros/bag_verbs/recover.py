"""``neony_bag recover``: copy a bag (also one whose recorder was killed) into a finished one."""

from pathlib import Path

from neony_ros.bag.reader import BagReader

HELP = 'copy a bag (also one whose recorder was killed) into a finished one'
DESCRIPTION = ('Copy every readable message, with its times, topics, definitions and '
               'QoS, into a new bag folder with a summary in each file and metadata.yaml, so '
               'that rosbags, ros2 bag and Foxglove open it. The original is not changed.')


def add_arguments(parser) -> None:
    parser.add_argument('bag', nargs='+', help='bag folder(s) or .mcap file(s)')
    parser.add_argument('-o', '--output', required=True, help='the new bag folder')
    parser.add_argument('--compression-format', choices=['none', 'zstd', 'lz4'],
                        help='MCAP chunk compression of the copy')


def main(args) -> int:
    from neony_ros.bag.recover import recover
    reader = recover([Path(b) for b in args.bag], Path(args.output),
                     compression=args.compression_format or 'none',
                     progress=lambda n: print(f'  {n} messages copied', flush=True))
    if reader.notice:
        print(reader.notice)
    if reader.skipped:
        lost = ', '.join(f'{c.path.name} at byte {c.offset}' for c in reader.skipped)
        many = len(reader.skipped) != 1
        print(f'{len(reader.skipped)} damaged chunk{"s" if many else ""} could not be read, '
              f'so {"their" if many else "its"} messages are not in the copy: {lost}.')
    copy = BagReader(Path(args.output))  # what was copied (less than the source's count if
    topics = len(copy.topics)            # chunks were damaged)
    print(f'{args.output}: {copy.message_count} messages on {topics} '
          f'topic{"" if topics == 1 else "s"}, a finished bag.')
    return 0
