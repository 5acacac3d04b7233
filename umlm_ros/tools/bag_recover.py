"""Make a killed recording readable again: ``ros2 run umlm_ros bag_recover BAG``.

A ``bag_recorder`` that was killed (SIGKILL, a crash) leaves a bag directory with an
MCAP file that has every chunk written before the kill but no summary, no footer and no
``metadata.yaml``; rosbags' reader refuses such a file. This tool reads its complete records
in order (:func:`umlm_ros.nodes.bag_storage.scan_mcap`) and writes them into a new, complete
bag (:func:`~umlm_ros.nodes.bag_storage.recover_bag`): the same topics, types, offered QoS and
timestamps, with ``metadata.yaml``. The original is left as it is. On a ROS install,
``ros2 bag reindex BAG`` rebuilds the ``metadata.yaml`` of a bag whose files are readable.

Exit code 0 once the new bag is written, 2 if ``BAG`` holds no single ``.mcap`` file or the
output exists.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from rosbags.rosbag2 import WriterError

from umlm_ros.nodes.bag_storage import recover_bag, scan_mcap


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="bag_recover",
        description="Rewrite the complete chunks of a killed recording (a rosbag2 directory "
                    "with one MCAP file) as a complete bag with metadata.yaml.",
    )
    parser.add_argument("bag", type=Path, help="the bag directory (or its .mcap file)")
    parser.add_argument("--output", type=Path, default=None,
                        help="the new bag directory (default: BAG_recovered beside BAG)")
    return parser


def main(args: Sequence[str] | None = None) -> int:
    """Recover the bag; return the exit code (0 written, 2 bad input)."""
    options = _parser().parse_args(args)
    source: Path = options.bag
    bag_dir = source.parent if source.is_file() else source
    output = options.output or bag_dir.with_name(f"{bag_dir.name}_recovered")
    files = [source] if source.is_file() else sorted(source.glob("*.mcap"))
    if len(files) != 1:
        print(f"bag_recover: {source} holds {len(files)} .mcap files, expected one",
              file=sys.stderr)
        return 2
    if output.exists():
        print(f"bag_recover: {output} exists already; not overwriting", file=sys.stderr)
        return 2
    scan = scan_mcap(files[0])
    if scan.complete:
        print(f"bag_recover: {files[0]} is complete (it has its summary); copying it anyway")
    elif scan.error:
        print(f"bag_recover: {files[0]} ends in an incomplete record ({scan.error}); "
              "keeping what comes before it")
    try:
        counts = recover_bag(source, output)
    except WriterError as error:
        print(f"bag_recover: {error}", file=sys.stderr)
        return 2
    lines = "".join(f"\n  {name}: {count}" for name, count in sorted(counts.items()))
    print(f"bag_recover: {sum(counts.values())} messages on {len(counts)} topics written to "
          f"{output}{lines}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
