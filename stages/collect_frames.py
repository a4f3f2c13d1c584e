"""Collect Pendulum trajectories as RGB frames over the training textures (paper §6.2).

    python -m stages.collect_frames --params params.yaml --out data/pendulum/frames

Random exploration of the Pendulum task (``textures.collect``), observed through
:class:`pcrl.envs.textures.TexturedPendulum`: each trajectory over a fresh instance of one
of the ``textures.train`` families. Writes ``<out>/frames.parquet`` (``obs`` a fixed-size uint8 list
of ``size × size × 3``; truth ``theta``, ``omega``, ``texture``) and ``<out>/frames.mcap`` (frames as
``foxglove.RawImage``), streamed one row group at a time, and ``<out>/collect.json`` (counts).

Only an env with a ``textures`` block has frames. For every other env the stage writes
``<out>/none.json`` in well under a second, so that one pipeline serves every env.
"""

from __future__ import annotations

import argparse

from pcrl import cli
from pcrl.atomic import atomic_dir, write_json
from pcrl.data.exploration import random_exploration
from pcrl.data.trajectories import StepSchema, write_trajectories
from pcrl.envs import make_env
from pcrl.envs.textures import TRUTH, TexturedPendulum
from pcrl.params import Params, load_params


def collect(args: argparse.Namespace, params: Params) -> None:
    cfg = params.active
    textures = cfg.textures
    with atomic_dir(args.out) as out:
        if textures is None:
            write_json(out / "none.json", {"textures": None, "kind": cfg.kind})
            return
        steps = textures.collect.steps
        env = TexturedPendulum(make_env(cfg, max_steps=steps, goal_terminates=False), textures.train, textures.size)
        schema = StepSchema((textures.size, textures.size, 3), 1, TRUTH, obs_dtype="uint8")
        recorded = textures.model_dump(include={"size", "train", "collect"})
        meta = {"env": params.env, "seed": cfg.seed, "textures": recorded}
        with write_trajectories(out / "frames.parquet", out / "frames.mcap", schema, meta) as writer:
            random_exploration(
                env,
                writer,
                textures.collect.trajectories,
                steps,
                cfg.seed,
                lambda info: {name: info[name] for name in TRUTH},
                progress=not args.no_progress,
                hold_steps=textures.collect.hold_steps,
            )
            frames = writer.n_rows
        write_json(out / "collect.json", {"frames": frames, "trajectories": textures.collect.trajectories})


def main() -> None:
    p = cli.parser(__doc__)
    p.add_argument("--out", required=True, help="output folder: the frame trajectories")
    cli.run(collect, p.parse_args(), load_params)


if __name__ == "__main__":
    main()
