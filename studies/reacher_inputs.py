"""Why the CPC embedding helps as an *input* on Reacher: two controls for the ``features`` scheme.

    python -m studies.reacher_inputs --cpc models/reacher_features/cpc.pt --seeds 0 1 2 \\
        --runs metrics/reacher_features/ppo --work metrics/reacher_features/inputs \\
        --out metrics/reacher_features/inputs.json

``features`` (sparse reward, policy input ``[s, g_enc(s)]``) differs from ``sparse`` (input ``s``) in
two ways: the encoder's input standardisation — ``(s − mean) · 1/std`` over the collected states,
which Reacher's raw observation lacks (joint velocities span ±20, the target ±0.2) — and the
trained encoder itself. Two controls, each the sparse reward under the env's PPO, budget and seeds:

- ``standardized``: the input is ``(s − mean) · 1/std`` with the trained encoder's own statistics,
  no embedding;
- ``random_features``: ``[s, g(s)]`` with ``g`` an *untrained* encoder of the same architecture and
  the same standardisation (torch seeded with the run's seed).

Their runs go to ``--work`` (``ppo/seed<N>/<scheme>.json`` and ``_curve.tsv``, as train_ppo writes
them); ``--out`` gets the pipeline's summary statistics (``pcrl.analysis.summary.summarize``: final success,
AUC, bootstrap intervals, probability of beating ``sparse``) over the controls and the pipeline's
``--runs`` of the same seeds together. ``--summarize-only`` skips the training and summarises the
runs already in ``--work``.
"""

from __future__ import annotations

import argparse
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import torch

from pcrl.analysis.summary import collect_runs, summarize
from pcrl.atomic import write_json, write_tsv
from pcrl.config import CpcConfig
from pcrl.envs import make_env
from pcrl.params import load_params
from pcrl.reporting.study_provenance import Part, record_study
from pcrl.representation.cpc import CPC, load_cpc
from pcrl.representation.frozen import frozen_embedding
from pcrl.rl import rewards
from pcrl.rl.ppo import RunSpec, train_run
from pcrl.rl.rewards import CONTROL, Learner, Scheme, SchemeRun, Trainer
from pcrl.rl.rewards.features import Features, ObservationMap, with_embedding

ROOT = Path(__file__).resolve().parents[1]


def input_run(trainer: Trainer, name: str, features: Features) -> SchemeRun:
    """The sparse task, the policy seeing ``features(s)``."""
    cfg = trainer.env
    dim = features(np.zeros((1, *make_env(cfg).observation_space.shape), np.float32)).shape[1]
    model = trainer.learner(lambda: make_env(cfg), trainer.seed, wrap=lambda v: ObservationMap(v, features, dim))
    act = trainer.greedy(model)
    return SchemeRun([Learner(name, model, 1.0)], lambda obs, infos: act(features(obs)), lambda: make_env(cfg))


def standardized(trainer: Trainer) -> SchemeRun:
    cpc = load_cpc(trainer.cpc)
    mean, scale = cpc.obs_mean.numpy(), cpc.obs_scale.numpy()
    return input_run(trainer, "standardized", lambda obs: ((np.asarray(obs, np.float32) - mean) * scale))


def random_features(trainer: Trainer) -> SchemeRun:
    blob = torch.load(trainer.cpc, map_location="cpu", weights_only=True)
    trained = load_cpc(trainer.cpc)
    torch.manual_seed(trainer.seed)
    fresh = CPC(tuple(blob["obs_shape"]), CpcConfig(**blob["config"]))
    fresh.obs_mean.copy_(trained.obs_mean)
    fresh.obs_scale.copy_(trained.obs_scale)
    return input_run(trainer, "random_features", with_embedding(frozen_embedding(fresh.eval())))


CONTROLS = {"standardized": standardized, "random_features": random_features}
for _name, _build in CONTROLS.items():  # registered in every process that imports this module
    rewards.SCHEMES[_name] = Scheme(_name, families=CONTROL, colour="#bcbd22", build=_build)


def run(spec: RunSpec) -> tuple[RunSpec, object]:
    torch.set_num_threads(1)
    return spec, train_run(spec)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--params", default=str(ROOT / "params.yaml"))
    p.add_argument("--env", default="reacher_features")
    p.add_argument("--cpc", required=True, help="the env's trained encoder (train_cpc)")
    p.add_argument("--seeds", type=int, nargs="+", required=True)
    p.add_argument("--runs", required=True, help="the env's train_ppo metrics (seed*/), summarised with the controls")
    p.add_argument("--work", required=True, help="folder for the controls' runs")
    p.add_argument("--out", required=True, help="output JSON")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--summarize-only", action="store_true", help="summarise the runs already in --work")
    args = p.parse_args()
    params = load_params(args.params)
    cfg = params.envs[args.env]
    work = Path(args.work)
    specs = [
        RunSpec(cfg, cfg.ppo, scheme, seed, cpc=Path(args.cpc), progress_position=i)
        for i, (seed, scheme) in enumerate((s, c) for s in args.seeds for c in CONTROLS)
    ]
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(args.workers, mp_context=ctx) as pool:
        for spec, result in pool.map(run, [] if args.summarize_only else specs):
            folder = work / "ppo" / f"seed{spec.seed}"
            write_tsv(folder / f"{spec.scheme}_curve.tsv", result.curve)
            write_json(folder / f"{spec.scheme}.json", {"env": args.env, "scheme": spec.scheme, "seed": spec.seed,
                                                        "final": result.final})  # fmt: skip
    runs = collect_runs(Path(args.runs)) | collect_runs(work / "ppo")
    runs = {s: [r for r in items if r[1]["seed"] in args.seeds] for s, items in runs.items()}
    summary = summarize(runs, params.statistics)
    write_json(args.out, {"env": args.env, "seeds": args.seeds, "timesteps": cfg.ppo.timesteps, "schemes": summary})
    part = Part(keys=[f"envs.{args.env}", "statistics"], env=args.env, reads=[args.env])
    record_study(args.out, __spec__.name, {args.env: part}, params_file=args.params, keep_others=False)
    for scheme, numbers in summary.items():
        success, auc = (numbers["intervals"][key]["mean"] for key in ("success_rate", "success_auc"))
        print(f"{scheme}: success {success['estimate']:.2f} [{success['low']:.2f}, {success['high']:.2f}]"
              f" AUC {auc['estimate']:.2f} [{auc['low']:.2f}, {auc['high']:.2f}]")  # fmt: skip


if __name__ == "__main__":
    main()
