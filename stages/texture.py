"""Measure how much each frame encoder attends to the background (paper §6.2).

    python -m stages.texture --params params.yaml --models models/pendulum/frames --out metrics/pendulum/texture

Renders ``textures.probe.states`` Pendulum states over every family (the held-out one included)
and compares their embeddings by every CPC (``cpc_batch``, ``cpc_walk``) and by the autoencoder
(:mod:`pcrl.analysis.texture_probe`): linear probe R² of (cos θ, sin θ, ω) on the held-out family, adjusted
Rand index of its k-means clusters against each training family's, and the cross-texture distance
relative to the distance between states. Writes ``<out>/texture.json`` (every encoder's numbers and
training numbers), ``<out>/headline.json`` (the DVC metric: per encoder the three numbers on the
held-out family, the probe's R² as the mean of cos θ's and sin θ's), ``<out>/frames.png`` (example
frames of every family) and ``<out>/clusters.png`` (the paper's texture figure for every encoder).

For an env without a ``textures`` block it writes ``<out>/texture.json`` as ``{"textures": null}``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from pcrl import cli
from pcrl.analysis.texture_probe import compare, frames_on, probe_states
from pcrl.atomic import atomic_dir, write_json
from pcrl.errors import DataError
from pcrl.params import Params, load_params
from pcrl.reporting.plotting import plot_texture_clusters, plot_texture_examples
from pcrl.representation.autoencoder import load_autoencoder
from pcrl.representation.cpc import embed, load_cpc, usable_embeddings

EXAMPLES = 5
"""Example frames per family in ``frames.png``."""


def texture(args: argparse.Namespace, params: Params) -> None:
    cfg = params.active
    textures = cfg.textures
    if textures is None:
        with atomic_dir(args.out) as out:
            write_json(out / "texture.json", {"textures": None})
        return
    torch.set_num_threads(1)
    models = Path(args.models)
    if (models / "none.json").is_file():
        raise DataError(f"{models}: holds no encoders (train_frames ran for an env without textures)")
    encoders = {name: load_cpc(models / f"{name}.pt") for name in textures.cpc_configs()}
    encoders["autoencoder"] = load_autoencoder(models / "autoencoder.pt")
    training = read_training(models / "train.json", [*encoders, "frames", "steps"])
    probe = textures.probe
    states = probe_states(probe.states, probe.seed)
    families = [*textures.train, textures.held_out]
    frames = {f: frames_on(f, states, textures.size, probe.instances, probe.seed) for f in families}
    results, labels = {}, {}
    for name, model in encoders.items():
        source = str(models / f"{name}.pt")
        encode = lambda obs, m=model, s=source: usable_embeddings(embed(m, obs), s)  # noqa: E731
        results[name], labels[name] = compare(
            encode, frames, states, textures.train, textures.held_out, probe.k, probe.ridge, probe.seed
        )
        results[name]["training"] = training[name]
    held = textures.held_out
    report = {"held_out": held, "train": textures.train, "probe_states": probe.states, "frames": training["frames"]}
    with atomic_dir(args.out) as out:
        write_json(out / "texture.json", {**report, "steps": training["steps"], **results})
        write_json(out / "headline.json", headline(results, held), sort_keys=False)
        order = np.argsort(states.theta[:EXAMPLES])
        plot_texture_examples({f: frames[f][order] for f in families}, held, out / "frames.png")
        ari = {name: r["ari"]["per_family"] for name, r in results.items()}
        title = f"{params.env}: k-means (k={probe.k}) of each family's embeddings, at the rod tip (radius grows with ω)"
        plot_texture_clusters(states.theta, states.omega, labels, ari, probe.k, title, out / "clusters.png")
    summary = ", ".join(
        f"{name} R² {r['probe_r2'][held]['cos_theta']:.2f}/{r['probe_r2'][held]['sin_theta']:.2f}"
        f" ARI {r['ari'][held]:.2f} distance {r['cross_texture_distance'][held]:.2f}"
        for name, r in results.items()
    )
    print(f"texture ({held}): {summary}")


def headline(results: dict, held: str) -> dict[str, dict[str, float]]:
    """The few numbers ``dvc metrics show`` lists: each encoder's on the held-out family."""
    r2 = {name: (r["probe_r2"][held]["cos_theta"] + r["probe_r2"][held]["sin_theta"]) / 2
          for name, r in results.items()}
    ari = {name: r["ari"][held] for name, r in results.items()}
    distance = {name: r["cross_texture_distance"][held] for name, r in results.items()}
    numbers = {"probe_r2": r2, "ari": ari, "cross_texture_distance": distance}
    return {key: {name: round(v, 4) for name, v in values.items()} for key, values in numbers.items()}


def read_training(path: Path, keys: list[str]) -> dict:
    """train_frames' numbers, with ``keys`` (one per encoder the params name)."""
    try:
        training = json.loads(path.read_text())
    except FileNotFoundError:
        raise DataError(f"{path}: file not found (run the train_frames stage)") from None
    except ValueError as err:
        raise DataError(f"{path}: not JSON ({err})") from None
    missing = [k for k in keys if k not in training]
    if missing:
        raise DataError(f"{path}: no {', '.join(missing)} (re-run train_frames)")
    return training


def main() -> None:
    p = cli.parser(__doc__)
    p.add_argument("--models", required=True, help="the train_frames stage's output folder")
    p.add_argument("--out", required=True, help="output folder: texture.json and the figures")
    cli.run(texture, p.parse_args(), load_params)


if __name__ == "__main__":
    main()
