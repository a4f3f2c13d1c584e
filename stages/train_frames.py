"""Train CPC and the autoencoder baseline on the Pendulum frames, on equal terms (paper §6.2).

    python -m stages.train_frames --params params.yaml --data data/pendulum/frames \\
        --out models/pendulum/frames

One CPC per entry of ``textures.negatives`` (``textures.cpc``: Table A.2's conv encoder and GRU
context; negatives from the whole batch, or from the window's own walk) and :mod:`pcrl.representation.autoencoder`
(the same encoder, a decoder, pixel reconstruction) train on ``<data>/frames.parquet`` with the same
budget and seed. Writes ``<out>/cpc_<negatives>.pt``, ``<out>/autoencoder.pt`` and
``<out>/train.json`` (each CPC's InfoNCE and top-1 accuracy, the autoencoder's reconstruction error,
steps; the wall times go to the log only, so equal inputs give equal bytes). A CPC whose accuracy on
the held-out walks (``textures.cpc.held_out``) does not reach ``textures.cpc.min_accuracy_ratio`` ×
chance fails the stage, nothing written.

For an env without a ``textures`` block it writes ``<out>/none.json`` only.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch

from pcrl import cli
from pcrl.atomic import atomic_dir, write_json
from pcrl.data.trajectories import read_parquet
from pcrl.errors import DataError
from pcrl.params import Params, load_params
from pcrl.representation.autoencoder import save_autoencoder, train_autoencoder
from pcrl.representation.cpc import check_quality, save_cpc, train_cpc


def train(args: argparse.Namespace, params: Params) -> None:
    cfg = params.active
    textures = cfg.textures
    if textures is None:
        with atomic_dir(args.out) as out:
            write_json(out / "none.json", {"textures": None})
        return
    torch.set_num_threads(1)  # bit-for-bit repeatable
    data = read_frames(Path(args.data))
    progress = not args.no_progress
    models, report, minutes = {}, {"frames": len(data)}, {}
    for name, settings in textures.cpc_configs().items():
        start = time.perf_counter()
        cpc = train_cpc(data.obs, data.episode, settings, cfg.seed, progress=progress, block="textures.cpc")
        check_quality(cpc, settings, data.obs, block="textures.cpc")
        models[name] = (cpc.model, settings)
        report[name] = {
            "loss": cpc.loss,
            "accuracy_mean": cpc.mean_accuracy(held_out=False),
            "held_out_accuracy_mean": cpc.mean_accuracy(),
            "chance_accuracy": cpc.chance,
        }
        report["steps"] = cpc.curve[-1]["step"]
        minutes[name] = (time.perf_counter() - start) / 60
    start = time.perf_counter()
    autoencoder = train_autoencoder(data.obs, data.episode, textures.cpc, cfg.seed, progress=progress)
    report["autoencoder"] = {"loss": autoencoder.loss, "first_loss": autoencoder.curve[0]["loss"]}
    minutes["autoencoder"] = (time.perf_counter() - start) / 60
    with atomic_dir(args.out) as out:
        for name, (model, settings) in models.items():
            save_cpc(model, settings, str(out / f"{name}.pt"), extra={"env": params.env, "seed": cfg.seed})
        save_autoencoder(autoencoder.model, textures.cpc, out / "autoencoder.pt")
        write_json(out / "train.json", report)
    print("train_frames: " + ", ".join(f"{name} {m:.1f} min" for name, m in minutes.items()))


def read_frames(folder: Path):
    """The collect_frames stage's frames, or a one-line error if that stage wrote none."""
    if (folder / "none.json").is_file():
        raise DataError(f"{folder}: holds no frames (collect_frames ran for an env without textures)")
    data = read_parquet(folder / "frames.parquet")
    if data.obs.dtype.name != "uint8" or data.obs.ndim != 4:
        raise DataError(f"{folder / 'frames.parquet'}: not frames (obs {data.obs.dtype} {data.obs.shape[1:]})")
    return data


def main() -> None:
    p = cli.parser(__doc__)
    p.add_argument("--data", required=True, help="the collect_frames stage's output folder")
    p.add_argument("--out", required=True, help="output folder: both encoders and their training numbers")
    cli.run(train, p.parse_args(), load_params)


if __name__ == "__main__":
    main()
