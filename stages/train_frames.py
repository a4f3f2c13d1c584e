"""Train CPC and the autoencoder baseline on the Pendulum frames, on equal terms (paper §6.2).

    python -m stages.train_frames --params params.yaml --data data/pendulum/frames --out models/pendulum/frames

CPC (``textures.cpc``: Table A.2's conv encoder and GRU context) and :mod:`pcrl.autoencoder` (the
same encoder, a decoder, pixel reconstruction) train on ``<data>/frames.parquet`` with the same
budget, batches and seed. Writes ``<out>/cpc.pt``, ``<out>/autoencoder.pt`` and ``<out>/train.json``
(CPC's InfoNCE and top-1 accuracy, the autoencoder's reconstruction error, steps). A CPC that does
not reach ``textures.cpc.min_accuracy_ratio`` × chance fails the stage, nothing written.

For an env without a ``textures`` block it writes ``<out>/none.json`` only.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch

from pcrl import cli
from pcrl.atomic import atomic_dir, write_json
from pcrl.autoencoder import save_autoencoder, train_autoencoder
from pcrl.config import Params
from pcrl.cpc import save_cpc, train_cpc
from pcrl.data import read_parquet
from pcrl.errors import DataError, TrainingError


def train(args: argparse.Namespace, params: Params) -> None:
    cfg = params.active
    textures = cfg.textures
    if textures is None:
        with atomic_dir(args.out) as out:
            write_json(out / "none.json", {"textures": None})
        return
    torch.set_num_threads(1)  # bit-for-bit repeatable
    data = read_frames(Path(args.data))
    start = time.perf_counter()
    progress = not args.no_progress
    cpc = train_cpc(data.obs, data.episode, textures.cpc, cfg.seed, progress=progress)
    accuracy, chance = sum(cpc.accuracy) / len(cpc.accuracy), 1 / textures.cpc.batch_size
    if accuracy < textures.cpc.min_accuracy_ratio * chance:
        raise TrainingError(
            f"textures.cpc.min_accuracy_ratio: top-1 accuracy {accuracy:.3f} is {accuracy / chance:.1f}× chance,"
            f" below {textures.cpc.min_accuracy_ratio:g}×: the encoder has not learned; try more textures.cpc.epochs"
        )
    cpc_minutes = (time.perf_counter() - start) / 60
    autoencoder = train_autoencoder(data.obs, data.episode, textures.cpc, cfg.seed, progress=progress)
    with atomic_dir(args.out) as out:
        save_cpc(cpc.model, textures.cpc, str(out / "cpc.pt"), extra={"env": params.env, "seed": cfg.seed})
        save_autoencoder(autoencoder.model, textures.cpc, out / "autoencoder.pt")
        write_json(
            out / "train.json",
            {
                "frames": len(data),
                "steps": cpc.curve[-1]["step"],
                "cpc": {"loss": cpc.loss, "accuracy_mean": accuracy, "chance_accuracy": chance},
                "autoencoder": {"loss": autoencoder.loss, "first_loss": autoencoder.curve[0]["loss"]},
            },
        )
    total = (time.perf_counter() - start) / 60
    print(f"train_frames: CPC {cpc_minutes:.1f} min, autoencoder {total - cpc_minutes:.1f} min")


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
    cli.run(train, p.parse_args())


if __name__ == "__main__":
    main()
