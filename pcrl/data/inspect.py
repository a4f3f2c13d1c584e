"""Check a trajectory file and print what it holds.

    python -m pcrl.data.inspect data/umaze/trajectories.mcap [data/umaze/trajectories.parquet ...]

Reads each file the way the pipeline does (checksums, row counts, step numbering); a damaged file
prints one line naming it and the command exits 1.
"""

from __future__ import annotations

import argparse
import sys

from pcrl.data.trajectories import read_mcap, read_parquet
from pcrl.errors import DataError


def describe(path: str) -> str:
    data = read_mcap(path) if path.endswith(".mcap") else read_parquet(path)
    episodes = len(set(data.episode.tolist()))
    shape = "x".join(map(str, data.meta["obs_shape"]))
    return (
        f"{path}: env {data.meta.get('env')}, {episodes} trajectories, {len(data)} steps, "
        f"obs {shape}, ground truth {sorted(data.truth)}, reward sum {data.reward.sum():g}"
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("files", nargs="+", help=".mcap or .parquet trajectory files")
    args = p.parse_args(argv)
    try:
        for path in args.files:
            print(describe(path))
    except DataError as err:
        print(f"inspect: error: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
