"""Check ``params.yaml`` before any other stage runs: the first stage of the pipeline.

    python -m stages.check_params --params params.yaml --out models/umaze/params.ok

DVC fills ``${env}`` into every stage's paths and keys before it runs one, so an env that is no
block of ``envs`` (``dvc exp run -S env=nope``) would otherwise end in DVC's own "Parameters ...
missing" about the first stage's keys. This stage reads only ``env``, validates the whole file and
on an unknown env names the known ones, in one line; every stage descends from its output. The
output says only which env was checked, so a rerun of this stage changes nothing downstream.
"""

from __future__ import annotations

import argparse

from pcrl import cli
from pcrl.atomic import write_text
from pcrl.params import Params, load_params


def check(args: argparse.Namespace, params: Params) -> None:
    write_text(args.out, f"envs.{params.env}: valid\n")


def main() -> None:
    p = cli.parser(__doc__)
    p.add_argument("--out", required=True, help="output: a one-line note that the env's params are valid")
    cli.run(check, p.parse_args(), load_params)


if __name__ == "__main__":
    main()
