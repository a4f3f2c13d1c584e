"""The encoder tables: §6.1's CPC as PPO's features, §6.2's textures (what the encoders read across
backgrounds) and CPC's accuracy per env against its quality gate."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from pcrl.reporting.formatting import fixed, table
from pcrl.reporting.paper import PAPER_SUCCESS
from pcrl.reporting.summaries import Json, present, read_json, read_schemes
from pcrl.reporting.tables.control import CONTROL_ENVS
from pcrl.reporting.tables.runs import runs_table

ENVS = (*PAPER_SUCCESS, *CONTROL_ENVS, "antmaze", "reacher_features")
"""Every env folder of the committed metrics, in the tables' order."""
TEXTURE_ENCODERS = {
    "cpc_batch": "`cpc_batch` (in-batch negatives: the paper's InfoNCE)",
    "cpc_walk": "`cpc_walk` (negatives from the window's own walk)",
    "autoencoder": "`autoencoder`",
}
"""The encoders of the texture study (§6.2) in table order, with their row labels."""


def features_runs(folder: Path) -> str:
    """§6.1 on Reacher (``reacher_features``): ``sparse``, ``features``, ``embedding``."""
    return runs_table(present(folder, ["reacher_features"]), "setup")


def features_inputs(folder: Path, env: str = "reacher_features") -> str:
    """§6.1's controls (``studies/reacher_inputs.py``, ``inputs.json``): the study's own arms, not
    the pipeline's schemes."""
    schemes = read_json(folder / env / "inputs.json")["schemes"]
    controls = {name: s for name, s in schemes.items() if name not in read_schemes(folder, env)}
    return runs_table([("control", controls)], "setup")


def _texture_row(label: str, e: Json, held: str, train: Sequence[str]) -> list[str]:
    """One encoder of texture.json as a row of :func:`texture_table`."""
    r2, ari, gap, training = e["probe_r2"], e["ari"], e["cross_texture_distance"], e["training"]
    probe = {part: f"{fixed(r2[part]['cos_theta'])} / {fixed(r2[part]['sin_theta'])}" for part in (held, "train")}
    families = ", ".join(f"{family} {fixed(ari['per_family'][family])}" for family in train)
    accuracy = "—"
    if "accuracy_mean" in training:
        times = training["accuracy_mean"] / training["chance_accuracy"]
        accuracy = f"{training['accuracy_mean']:.0%} ({times:.0f}× chance)"
    return [
        label,
        f"{probe[held]} ({probe['train']})",
        fixed(r2[held]["omega"]),
        f"{fixed(ari[held])} ({families})",
        f"{fixed(gap[held])} ({fixed(gap['train'])})",
        accuracy,
    ]


def texture_table(folder: Path, env: str = "pendulum") -> str:
    """§6.2: per encoder, how well a linear probe reads the angle on the held-out background, how
    the k-means clusters of a training background and the held-out one agree (ARI), how far a
    state's embeddings over two backgrounds lie apart relative to two states', and CPC's accuracy."""
    data = read_json(folder / env / "texture" / "texture.json")
    held = data["held_out"]
    header = [
        "encoder",
        f"R² cos θ / sin θ on {held} (training families)",
        f"R² ω on {held}",
        f"ARI training family ↔ {held}",
        f"cross-texture distance, {held} (training families)",
        "CPC top-1 accuracy",
    ]
    encoders = [(label, data[name]) for name, label in TEXTURE_ENCODERS.items() if name in data]
    rows = [_texture_row(label, encoder, held, data["train"]) for label, encoder in encoders]
    return table(header, rows)


def cpc_table(folder: Path) -> str:
    """CPC per env: its gradient steps, its final top-1 accuracy on training windows and on the
    held-out walks against chance, and the ``train_cpc`` quality gate (``cpc.min_accuracy_ratio``,
    on the held-out walks). Results made before CPC held walks out show — there."""
    rows = []
    for env in (e for e in ENVS if (folder / e / "cpc.json").exists()):
        cpc, params = read_json(folder / env / "cpc.json"), read_json(folder / env / "summary.json")["params"]["cpc"]
        chance, held = cpc["chance_accuracy"], cpc.get("held_out_accuracy_mean")
        gate = f"{params['min_accuracy_ratio']:g}×"
        held_cells = ["—", "—"] if held is None else [f"{held:.2f}", f"{held / chance:.1f}×"]
        rows.append([env, f"{cpc['steps']:,}", f"{cpc['accuracy_mean']:.2f}", held_cells[0], f"{chance:.3f}",
                     held_cells[1], gate])  # fmt: skip
    header = ["env", "gradient steps", "top-1 accuracy, training windows (mean over k)", "held-out walks", "chance",
              "held-out / chance", "gate"]  # fmt: skip
    return table(header, rows)
