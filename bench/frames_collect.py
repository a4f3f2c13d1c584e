"""Frame collection (the texture study): speed against rendering alone, and memory across sizes.

    python -m bench.frames_collect [--env pendulum] [--sizes 50 200]

Speed, in one process, the same random actions for the same number of frames: (1) ``render`` alone,
one frame per call over one background, as the env calls it; (2) the textured Pendulum's step loop
(Pendulum-v1 dynamics + rendering), no writing; (3) the collect_frames stage's loop, every frame
written to Parquet and to MCAP (a ``foxglove.RawImage``). Memory: the collect_frames stage as a child process for
each of ``--sizes`` trajectories, its peak RSS; the writer holds one row group (4,096 frames) at a
time, so the peak should not grow with the data set.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from bench._run import measure, params_file
from pcrl.data.exploration import random_exploration
from pcrl.data.trajectories import StepSchema, write_trajectories
from pcrl.envs import make_env
from pcrl.envs.textures import TRUTH, TexturedPendulum, make_texture, render
from pcrl.params import load_params


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--env", default="pendulum")
    p.add_argument("--trajectories", type=int, default=40, help="for the speed comparison")
    p.add_argument("--sizes", type=int, nargs=2, default=[50, 200], help="trajectories, for the memory comparison")
    args = p.parse_args()
    cfg = load_params().envs[args.env]
    textures = cfg.textures
    steps, size = textures.collect.steps, textures.size
    frames = args.trajectories * steps
    make = lambda: TexturedPendulum(  # noqa: E731
        make_env(cfg, max_steps=steps, goal_terminates=False), textures.train, size
    )

    rng = np.random.default_rng(0)
    background = make_texture(textures.train[0], size, rng)[None]
    angles = rng.uniform(-np.pi, np.pi, frames)
    t0 = time.perf_counter()
    for theta in angles:
        render(theta[None], background)
    render_rate = frames / (time.perf_counter() - t0)

    env = make()
    env.action_space.seed(0)
    env.reset(seed=0)
    t0 = time.perf_counter()
    for i in range(frames):
        if i and i % steps == 0:
            env.reset()
        env.step(env.action_space.sample())
    env_rate = frames / (time.perf_counter() - t0)

    schema = StepSchema((size, size, 3), 1, TRUTH, obs_dtype="uint8")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        with write_trajectories(Path(tmp) / "f.parquet", Path(tmp) / "f.mcap", schema, {"env": args.env}) as w:
            random_exploration(make(), w, args.trajectories, steps, 0, lambda i: {k: i[k] for k in TRUTH}, False)
        collect_rate = frames / (time.perf_counter() - t0)
        sizes = {name: (Path(tmp) / name).stat().st_size / frames for name in ("f.parquet", "f.mcap")}

    print(f"{frames} frames of {size}x{size}x3, {args.trajectories} trajectories of {steps} steps\n")
    print("| loop | frames/s | / render alone |")
    print("|---|---|---|")
    loops = {"render alone": render_rate, "env step + render": env_rate, "collect (Parquet + MCAP)": collect_rate}
    for name, rate in loops.items():
        print(f"| {name} | {rate:,.0f} | {rate / render_rate:.2f} |")
    print(f"\nbytes per frame: Parquet {sizes['f.parquet']:,.0f}, MCAP {sizes['f.mcap']:,.0f}\n")

    print("| trajectories | frames | peak RSS (MB) | wall (s) |")
    print("|---|---|---|---|")
    for n in args.sizes:
        params = params_file(args.env, textures={"collect": {**textures.collect.model_dump(), "trajectories": n}})
        out = params.parent / "frames"
        use = measure(["stages.collect_frames", "--params", str(params), "--out", str(out), "--no-progress"])
        print(f"| {n} | {n * steps:,} | {use.peak_rss_mb:,.0f} | {use.wall:.1f} |")


if __name__ == "__main__":
    main()
