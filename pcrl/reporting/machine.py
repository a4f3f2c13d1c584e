"""This machine: its CPU, the numeric kernels in effect, and whether it computes the committed bytes.

    python -m pcrl.reporting.machine            # CPU, kernels; the fingerprint against the committed one
    python -m pcrl.reporting.machine --write    # record this machine's fingerprint in metrics/fingerprint.json

The fingerprint runs each numeric path the pipeline takes for a moment, on the shipped U-Maze
block at a tiny budget: random walks on a small maze and on Pendulum, numpy's SIMD loops and its
OpenBLAS, k-means, a CPC fit (torch's kernels, MKL), a step of the convolutional encoder (oneDNN)
and a short PPO run: one digest each. Two machines that give the same digests take the same code
paths, so a pipeline re-run on one reproduces the other's committed bytes. The record holds the
params blocks it ran on (the check runs on those, whatever params.yaml says now) and a digest of
the code and library versions, so that other bytes from other code are told apart from a machine
that computes other bytes. Exit status: 0 the same bytes, 1 not.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
from collections.abc import Callable
from importlib.metadata import version
from pathlib import Path
from typing import Any

import numpy as np
import torch

from pcrl import kernels
from pcrl.atomic import write_json
from pcrl.codebase import ROOT, digest, files_digest, transitive_files
from pcrl.errors import PipelineError
from pcrl.params import load_params
from pcrl.reporting import console

RECORD = ROOT / "metrics" / "fingerprint.json"
LIBRARIES = ("numpy", "scipy", "scikit-learn", "torch", "stable-baselines3", "gymnasium", "mujoco")
MAZE = """
#########
#.......#
#.#####.#
#.#...#.#
#.#.#.#.#
#...#G..#
#########
"""
"""A small maze with a wall to go around, so that the walks and PPO see some structure."""


# The machine ------------------------------------------------------------------------------------
def cpu() -> str:
    """The CPU's name and its family/model/stepping, as /proc/cpuinfo gives them."""
    fields: dict[str, str] = {}
    info = Path("/proc/cpuinfo")
    for line in info.read_text().splitlines() if info.is_file() else []:
        key, _, value = (part.strip() for part in line.partition(":"))
        if key in ("model name", "cpu family", "model", "stepping") and key not in fields:
            fields[key] = value
    name = fields.get("model name", platform.processor() or platform.machine())
    ids = "/".join(fields[k] for k in ("cpu family", "model", "stepping") if k in fields)
    return f"{name} ({ids})" if ids else name


def cpu_flags() -> set[str]:
    info = Path("/proc/cpuinfo")
    for line in info.read_text().splitlines() if info.is_file() else []:
        if line.startswith("flags"):
            return set(line.partition(":")[2].split())
    return set()


def in_effect() -> dict[str, Any]:
    """What each library reports it dispatches to in this process, and the variables set."""
    import scipy.sparse.csgraph  # noqa: F401  (loads scipy's OpenBLAS, which threadpoolctl then sees)
    from numpy._core import _multiarray_umath as umath
    from threadpoolctl import threadpool_info

    blas = sorted({f"{lib['internal_api']} {lib.get('architecture')}" for lib in threadpool_info()
                   if lib["user_api"] == "blas"})  # fmt: skip
    return {
        "native": kernels.native(),
        "torch": torch.backends.cpu.get_cpu_capability(),
        "numpy": [t for t in umath.__cpu_dispatch__ if umath.__cpu_features__.get(t)],
        "blas": blas,
        "environment": {var: os.environ.get(var) for var in kernels.PINNED},
    }


def path_problems(effect: dict[str, Any], flags: set[str] | None = None) -> list[str]:
    """Where the kernels in effect are not the pinned AVX2 path, one line each."""
    flags = cpu_flags() if flags is None else flags
    problems = []
    if flags and not {"avx2", "fma"} <= flags:
        problems.append("this CPU has no AVX2 and FMA: it cannot take the pinned path")
    if effect["native"]:
        problems.append(f"{kernels.NATIVE}=1: every library chose its kernels by this CPU")
    if effect["torch"] != "AVX2":
        problems.append(f"torch dispatches to {effect['torch']}, not AVX2")
    above = [t for t in effect["numpy"] if t not in ("X86_V3",)]
    if above:
        problems.append(f"numpy dispatches to {', '.join(above)} (above AVX2)")
    for var, value in effect["environment"].items():
        if value != kernels.PINNED[var]:
            problems.append(f"{var} is {value!r}, not {kernels.PINNED[var]!r}")
    return problems


# The fingerprint --------------------------------------------------------------------------------
def shipped_blocks() -> dict[str, Any]:
    """The params blocks the fingerprint starts from, as ``params.yaml`` ships them."""
    params = load_params(ROOT / "params.yaml")
    return {env: params.envs[env].model_dump(mode="json") for env in ("umaze", "pendulum")}


def _tiny_configs(blocks: dict[str, Any]) -> tuple[Any, Any]:
    """The maze block shrunk to a tiny budget on :data:`MAZE`, and the Pendulum block."""
    from pydantic import ValidationError

    from pcrl.envs.gridworld import GridWorldEnv, GridWorldTask
    from pcrl.envs.pendulum import PendulumEnv

    try:
        umaze, pendulum = GridWorldEnv.model_validate(blocks["umaze"]), PendulumEnv.model_validate(blocks["pendulum"])
    except (ValidationError, KeyError, TypeError) as err:
        raise PipelineError(f"{RECORD.name}: its params blocks no longer fit the schema ({str(err).splitlines()[0]}); "
                            "record it again with --write") from None  # fmt: skip
    maze = umaze.model_copy(update={
        "task": GridWorldTask.model_validate({**umaze.task.model_dump(), "maze": MAZE, "max_steps": 30}),
        "collect": umaze.collect.model_copy(update={"trajectories": 24, "steps": 40}),
        "cpc": umaze.cpc.model_copy(update={"epochs": 1, "batch_size": 16, "held_out": 0.25}),
        "ppo": umaze.ppo.model_copy(update={"timesteps": 1024, "eval_every": 512, "eval_episodes": 4, "n_envs": 2,
                                            "n_steps": 128, "batch_size": 64, "n_epochs": 2}),
    })  # fmt: skip
    return maze, pendulum


def _array(*arrays: Any) -> str:
    return digest(b"".join(np.ascontiguousarray(a).tobytes() for a in arrays))[:16]


def fingerprint(blocks: dict[str, Any] | None = None) -> dict[str, str]:
    """A digest of each numeric path's bytes on a tiny run (about ten seconds in all), from the
    params ``blocks`` (default: :func:`shipped_blocks`). Each part has inputs of its own, so a digest
    that differs names the library that computed it."""
    from pcrl.analysis.geometry import fit_clusters
    from pcrl.envs import make_env
    from pcrl.representation.cpc import ConvEncoder, train_cpc
    from pcrl.rl.ppo import RunSpec, train_run

    maze, pendulum = _tiny_configs(shipped_blocks() if blocks is None else blocks)
    rng = np.random.default_rng(0)
    x64 = rng.normal(size=(600, 24))
    out: dict[str, str] = {}

    walk_env = make_env(maze, max_steps=maze.collect.steps, goal_terminates=False)
    obs, episode = _walks(walk_env, maze.collect.trajectories, maze.collect.steps, maze.seed)
    out["walks (gridworld)"] = _array(obs, episode)
    swings, _ = _walks(make_env(pendulum, max_steps=200), 4, 200, pendulum.seed)
    out["walks (pendulum)"] = _array(swings)
    out["numpy ufuncs (SIMD loops)"] = _array(np.exp(x64), np.tanh(x64), np.sin(x64), np.log1p(np.abs(x64)),
                                              np.exp(x64.astype(np.float32)), x64.sum(axis=0))  # fmt: skip
    out["numpy matmul (OpenBLAS)"] = _array(x64 @ x64.T, x64.astype(np.float32).T @ x64.astype(np.float32))
    many = rng.normal(size=(5000, 64))  # 20 chunks of k-means' 256 rows: their sum rounds by the thread count
    out["k-means (scikit-learn: OpenMP, OpenBLAS)"] = _array(fit_clusters(many, 4, 0).cluster_centers_)
    torch.set_num_threads(1)  # as the stages that train do (it caps scikit-learn's OpenMP threads too)
    cpc = train_cpc(obs, episode, maze.cpc.model_copy(update={"geodesic": None}), maze.seed, progress=False)
    out["cpc (torch, MKL)"] = _array(*(p.detach() for p in cpc.model.state_dict().values()))
    torch.manual_seed(0)
    conv = ConvEncoder((17, 17, 3), 16, 8)
    loss = conv(torch.rand(32, 17 * 17 * 3)).square().mean()
    loss.backward()
    out["conv encoder (torch, oneDNN)"] = _array(loss.detach(), *(p.grad for p in conv.parameters()))
    run = train_run(RunSpec(maze, maze.ppo, "sparse", 0, progress=False))
    out["ppo (torch, MKL, numpy)"] = _array(np.frombuffer(b"".join(run.policies.values()), np.uint8),
                                            np.array([row["success_rate"] for row in run.curve]))  # fmt: skip
    return out


def _walks(env: Any, trajectories: int, steps: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    env.action_space.seed(seed)
    obs, episode = [], []
    first, _ = env.reset(seed=seed)
    for n in range(trajectories):
        state = first if n == 0 else env.reset()[0]
        for _ in range(steps):
            obs.append(np.asarray(state, np.float32))
            episode.append(n)
            state, _, terminated, truncated, _ = env.step(env.action_space.sample())
            if terminated or truncated:
                break
    return np.stack(obs), np.asarray(episode, np.int64)


def inputs_digest(blocks: dict[str, Any]) -> str:
    """What the fingerprint executes: the project's code it imports, its params blocks, the libraries."""
    code = files_digest(transitive_files("pcrl.reporting.machine"))
    libraries = {name: version(name) for name in LIBRARIES}
    return digest(json.dumps([code, blocks, libraries], sort_keys=True).encode())[:16]


def compare(recorded: dict[str, Any] | None, inputs: str, digests: dict[str, str]) -> tuple[bool, list[str]]:
    """Whether ``digests`` are the recorded ones; the lines that say so (and, when they are not,
    whether the code or libraries changed since the record or the machine computes other bytes)."""
    if recorded is None:
        return False, [f"no committed fingerprint ({RECORD}): record one with --write"]
    differ = [name for name, value in digests.items() if recorded["digests"].get(name) != value]
    made = f"computed on {recorded.get('cpu')}"
    if not differ:
        return True, [f"same bytes as the committed fingerprint ({made}): this machine reproduces the committed "
                      "results"]  # fmt: skip
    if recorded.get("inputs") != inputs:
        return False, [f"other bytes than the committed fingerprint ({made}) in {', '.join(differ)}, from other "
                       "code or library versions than this checkout's: record it again with --write"]  # fmt: skip
    return False, [f"other bytes than the committed fingerprint ({made}) in: {', '.join(differ)}; this machine's "
                   "re-runs will not match the committed results"]  # fmt: skip


def probe() -> list[str]:
    """Per variable of :data:`pcrl.kernels.PINNED`: the digests that change when every other one
    is pinned and it is left to its library (on a CPU whose own choice is the pinned path, none)."""
    def digests(environ: dict[str, str]) -> dict[str, str]:
        env = {k: v for k, v in os.environ.items() if k not in kernels.PINNED} | environ | {kernels.NATIVE: "1"}
        done = subprocess.run([sys.executable, "-m", "pcrl.reporting.machine", "--digests"], env=env, cwd=ROOT,
                              capture_output=True, text=True, check=False)  # fmt: skip
        if done.returncode != 0:
            raise PipelineError(f"the fingerprint failed with {environ}: {done.stderr.strip()[-500:]}")
        return json.loads(done.stdout)

    pinned = digests(dict(kernels.PINNED))
    lines = []
    for var in kernels.PINNED:
        moved = [name for name, value in digests({k: v for k, v in kernels.PINNED.items() if k != var}).items()
                 if pinned[name] != value]  # fmt: skip
        lines.append(f"{var} left to its library: {', '.join(moved) if moved else 'the same bytes'}")
    return lines


def read_record(path: Path | None = None) -> dict[str, Any] | None:
    path = RECORD if path is None else path
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
        if not all(isinstance(data.get(key), dict) for key in ("digests", "blocks")):
            raise ValueError("expected digests and blocks")
        return data
    except (ValueError, AttributeError) as err:
        raise PipelineError(f"{path}: not a fingerprint record ({err}); record it again with --write") from None


def main(argv: list[str] | None = None, out: Callable[[str], None] = print) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--write", action="store_true", help=f"record this machine's fingerprint in {RECORD.name}")
    p.add_argument("--digests", action="store_true", help="print the fingerprint's digests as JSON, nothing else")
    p.add_argument("--probe", action="store_true",
                   help="which digests move when each pinned variable is left to the library (one process each)")
    args = p.parse_args(argv)
    try:
        if args.digests:
            out(json.dumps(fingerprint(), indent=1))
            return 0
        if args.probe:
            for line in probe():
                out(line)
            return 0
        effect = in_effect()
        out(f"CPU: {cpu()}")
        out(f"kernels: torch {effect['torch']}; numpy {' '.join(effect['numpy']) or 'baseline only'}; "
            f"{'; '.join(effect['blas'])}")  # fmt: skip
        out("pinned: " + ", ".join(f"{var}={value}" for var, value in effect["environment"].items()))
        for problem in path_problems(effect):
            out(f"not the pinned path: {problem}")
        recorded = None if args.write else read_record()
        blocks = shipped_blocks() if recorded is None else recorded["blocks"]  # params edits leave it alone
        digests, inputs = fingerprint(blocks), inputs_digest(blocks)
        if args.write:
            write_json(RECORD, {"cpu": cpu(), "kernels": effect, "inputs": inputs, "blocks": blocks,
                                "digests": digests})  # fmt: skip
            out(f"wrote {RECORD}")
            return 0
        same, lines = compare(recorded, inputs, digests)
        for line in lines:
            out(line)
        return 0 if same else 1
    except PipelineError as err:
        print(f"machine: error: {err}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    console.run(main)
