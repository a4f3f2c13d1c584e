"""Check ``params.yaml`` before any other stage runs, and name the code of the env's kind and schemes.

    python -m stages.check_params --out models/umaze/params.ok --code models/umaze/code

The first stage of the pipeline; DVC runs it on every ``dvc repro`` (``always_changed``), a few
seconds, so that nothing a params file can get wrong waits for a later stage: it validates the
whole file, every env block's schemes against its kind included (a scheme the kind cannot serve, a
scheme listed twice, ``ppo.input: centred`` on a control kind), not only the env it runs; an env
that is no block of ``envs`` (``dvc exp run -S env=nope``) is one line naming the known ones,
before DVC looks for that env's keys.

Its outputs: ``params.ok`` says which env was checked; ``code/kind.json`` and
``code/schemes.json`` list the files the env's kind and schemes execute, with their digests
(:mod:`pcrl.registry_code`). The later stages depend on those instead of on every module of the
two registries, so a new kind or scheme module reruns nothing of another env. Each run writes the
same bytes unless that code changed, so running it every time reruns nothing downstream.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from pcrl import cli
from pcrl.atomic import atomic_paths
from pcrl.params import Params, load_params
from pcrl.registry_code import CODE, registry_record
from pcrl.rl.rewards import check_schemes


def check(args: argparse.Namespace, params: Params) -> None:
    every = load_params(args.params)  # the whole file, untraced: which keys it holds is no result
    for env, cfg in every.envs.items():
        check_schemes(env, cfg)
    cfg = every.envs[params.env]  # the one key it reads as a result: the rest is validation
    records = {name: registry_record(name, cfg) for name in CODE}
    code = Path(args.code)
    with atomic_paths(args.out, *(code / f"{name}.json" for name in records)) as (ok, *files):
        ok.write_text(f"envs.{every.env}: valid\n")
        for path, record in zip(files, records.values(), strict=True):
            path.write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")


def main() -> None:
    p = cli.parser(__doc__)
    p.add_argument("--out", required=True, help="output: a one-line note that the env's params are valid")
    p.add_argument("--code", required=True, help="output folder: kind.json and schemes.json (module doc)")
    cli.run(check, p.parse_args(), load_params)


if __name__ == "__main__":
    main()
