"""The paper's claims set against the committed metrics (the ``verdicts`` section): each claim
(:data:`CLAIMS`) is a few checks (:mod:`pcrl.reporting.checks`), ``reproduced`` when every check
holds, ``partly`` when some do, ``not reproduced`` when none does."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pcrl.analysis.summary import BASELINE, ci
from pcrl.reporting.checks import Check, compare, matched_beats, near_perfect, relation_of, steadier, success_at
from pcrl.reporting.formatting import fixed, scheme_mean, signed, table
from pcrl.reporting.paper import PAPER_CLAIMS, PAPER_SUCCESS
from pcrl.reporting.summaries import KEYS, read_json, read_schemes
from pcrl.reporting.tables.attribution import DISTANCE_SOURCES, arm_beats, distance_source
from pcrl.reporting.tables.encoders import TEXTURE_ENCODERS


@dataclass(frozen=True)
class Claim:
    """A claim of the paper set against our metrics.

    Attributes:
        where: the paper's section, e.g. ``§5.2``.
        says: the claim, in the paper's terms.
        env: the env (or envs) it is about.
        headline: our numbers behind it, with intervals, from the metrics folder.
        checks: the rules that decide the verdict (:func:`judge`).
    """

    where: str
    says: str
    env: str
    headline: Callable[[Path], str]
    checks: tuple[Check, ...]


def judge(held: Sequence[bool]) -> str:
    """``reproduced`` when every check holds, ``partly`` when some do, ``not reproduced`` when none."""
    return "reproduced" if all(held) else "partly" if any(held) else "not reproduced"


def scores_line(folder: Path, env: str, schemes: Sequence[str], key: str) -> str:
    """``<score>: <scheme> <mean [interval]>, …`` for ``schemes`` of ``env``."""
    results = read_schemes(folder, env)
    return f"{KEYS[key]}: " + ", ".join(f"{name} {scheme_mean(results[name], key)}" for name in schemes)


def texture_number(folder: Path, encoder: str, measure: str) -> float:
    """A number of the texture study (Pendulum) on the held-out background: ``r2``, the probe's mean
    R² of cos θ and sin θ, or ``distance``, the cross-texture distance."""
    data = read_json(folder / "pendulum" / "texture" / "texture.json")
    held, e = data["held_out"], data[encoder]
    if measure == "r2":
        return float(np.mean([e["probe_r2"][held][k] for k in ("cos_theta", "sin_theta")]))
    return float(e["cross_texture_distance"][held])


def latent_gap(folder: Path, maze: str, preset: str = "paper") -> float:
    """The smallest latent − Euclidean Spearman over the seeds of ``preset`` on ``maze``."""
    runs = read_json(folder / "latent_seeds.json")[maze][preset].values()
    return min(r["spearman"]["latent"] - r["spearman"]["euclidean"] for r in runs)


def _gridworld_claim(maze: str, paper: tuple[float, float]) -> Claim:
    """§5.1's table on one maze: ``cluster`` above ``sparse``, at the end and at the matched budget."""

    def at_budget(folder: Path) -> bool:
        return relation_of(matched_beats(folder, maze)) == "better"

    return Claim(
        "§5.1, Table 1",
        f"clustering lifts success {paper[0]:.0%} → {paper[1]:.0%}",
        maze,
        lambda folder: scores_line(folder, maze, ("cluster", BASELINE), "success_rate"),
        (
            compare("better", maze, "cluster", BASELINE, "success_rate"),
            Check("cluster above sparse where sparse reaches the paper's sparse figure", at_budget),
        ),
    )


def _latent_check(maze: str) -> Check:
    """A check that the paper's embedding ranks ``maze``'s cells above Euclidean on every seed."""
    return Check(f"{maze}: latent above Euclidean on every seed", lambda folder: latent_gap(folder, maze) > 0)


def _latent_claim() -> Claim:
    """§5's global structure: the paper's embedding above Euclidean on every seed of every maze."""

    def headline(folder: Path) -> str:
        gaps = ", ".join(f"{maze} {signed(latent_gap(folder, maze))}" for maze in PAPER_SUCCESS)
        return f"paper's CPC, worst seed, Spearman latent − Euclidean: {gaps}"

    claim = "predictive coding understands the global structure of any maze"
    return Claim("§5", claim, "GridWorld mazes", headline, tuple(_latent_check(maze) for maze in PAPER_SUCCESS))


def _control_claim(where: str, env: str, shown: Sequence[str], key: str, checks: tuple[Check, ...]) -> Claim:
    """A claim about ``env``'s learning curves, headlined by ``key`` of the schemes ``shown``."""
    return Claim(where, PAPER_CLAIMS[env], env, lambda folder: scores_line(folder, env, shown, key), checks)


def _reacher_claim() -> Claim:
    """Appendix A.6: near-perfect by 750k steps (the paper's number), steadier than ``hand``."""

    def headline(folder: Path) -> str:
        at = ci(success_at(folder, "reacher", "embedding", 750_000), percent=True)
        return f"embedding at 750k: {at}; " + scores_line(folder, "reacher", ("embedding", "hand"), "success_rate")

    checks = (near_perfect("reacher", "embedding", 750_000), steadier("reacher", "embedding", "hand"))
    return Claim("A.6", PAPER_CLAIMS["reacher"], "reacher", headline, checks)


def _antmaze_claim() -> Claim:
    """§5.2: ``embedding`` above ``sparse`` and on par with ``hand``, where the runs end and how fast."""

    def headline(folder: Path) -> str:
        return "; ".join(scores_line(folder, "antmaze", ("embedding", "hand"), key) for key in KEYS)

    checks = (
        compare("better", "antmaze", "embedding", BASELINE, "success_rate"),
        compare("within noise", "antmaze", "embedding", "hand", "success_rate"),
        compare("within noise", "antmaze", "embedding", "hand", "success_auc"),
    )
    return Claim("§5.2", PAPER_CLAIMS["antmaze"], "antmaze", headline, checks)


FAR_MAZES = ("serpentine", "umaze_far", "four_rooms_far")
"""The mazes where every start, or most, lies far from the goal: sparse PPO's hardest case."""


def _far_spawn_claim() -> Claim:
    """§5.1's argument for shaping: from far-away spawns the sparse reward is not enough. Checked on
    each maze for the paper's ``cluster``, for ``potential`` with the maze's shipped distance (the
    walk-graph head: :func:`distance_source` names it), and, from the attribution study, for the
    same potential with Φ from CPC's z alone: predictive coding without a graph."""

    def label(maze: str, name: str) -> str:
        return f"{name} [{distance_source(maze)}]" if name == "potential" else name

    def headline(folder: Path) -> str:
        parts, study = [], []
        for maze in FAR_MAZES:
            results = read_schemes(folder, maze)
            shown = [name for name in ("potential", "cluster", BASELINE) if name in results]
            parts.append(f"{maze}: " + ", ".join(f"{label(maze, name)} {scheme_mean(results[name])}" for name in shown))
            z = arm_beats(folder, maze, "z", BASELINE)
            study.append(f"{maze} {ci(z)}" if z is not None else f"{maze} not run (its check fails)")
        line = "final success: " + "; ".join(parts)
        if any("not run" not in part for part in study):
            line += f"; potential [{DISTANCE_SOURCES[None]}] beats sparse on the far third, P: " + ", ".join(study)
        return line

    def above_sparse(maze: str, scheme: str) -> Check:
        check = compare("better", maze, scheme, BASELINE, "success_rate")
        return Check(f"{maze}: {label(maze, scheme)} above sparse (final success)", check.holds)

    def z_beats_sparse(maze: str) -> Check:
        def holds(folder: Path) -> bool:
            p = arm_beats(folder, maze, "z", BASELINE)
            return p is not None and relation_of(p) == "better"

        return Check(f"{maze}: potential [{DISTANCE_SOURCES[None]}] above sparse (far third, attribution study)", holds)

    checks = tuple(
        check
        for maze in FAR_MAZES
        for check in (
            above_sparse(maze, "cluster"),
            above_sparse(maze, "potential"),
            z_beats_sparse(maze),
        )
    )
    says = "a shaped reward reaches the goal from far-away spawns, where sparse cannot"
    return Claim("§5.1", says, ", ".join(FAR_MAZES), headline, checks)


def _texture_claim() -> Claim:
    """§6.2, with the paper's in-batch negatives: CPC reads the angle on the unseen background better
    than the autoencoder, and its embeddings move less with the background."""

    def headline(folder: Path) -> str:
        r2 = {name: fixed(texture_number(folder, name, "r2")) for name in TEXTURE_ENCODERS}
        return (
            f"probe R² on the unseen background: CPC {r2['cpc_batch']}, autoencoder {r2['autoencoder']}, "
            f"CPC with walk negatives {r2['cpc_walk']} (one run each)"
        )

    def reads_angle(folder: Path) -> bool:
        return texture_number(folder, "cpc_batch", "r2") > texture_number(folder, "autoencoder", "r2")

    def ignores_background(folder: Path) -> bool:
        return texture_number(folder, "cpc_batch", "distance") < texture_number(folder, "autoencoder", "distance")

    checks = (
        Check("CPC's probe R² above the autoencoder's", reads_angle),
        Check("CPC's cross-texture distance below the autoencoder's", ignores_background),
    )
    return Claim("§6.2", "CPC ignores the background, an autoencoder does not", "pendulum frames", headline, checks)


CLAIMS: tuple[Claim, ...] = (
    *(_gridworld_claim(maze, paper) for maze, paper in PAPER_SUCCESS.items() if paper is not None),
    _latent_claim(),
    _far_spawn_claim(),
    _control_claim(
        "§5.2",
        "pendulum",
        ("embedding", "hand", BASELINE),
        "success_auc",
        (
            compare("better", "pendulum", "embedding", BASELINE, "success_auc"),
            compare("better", "pendulum", "embedding", "hand", "success_auc"),
            compare("worse", "pendulum", "raw", "embedding", "success_rate"),
        ),
    ),
    _reacher_claim(),
    _control_claim(
        "A.5",
        "halfcheetah",
        ("embedding", "hand", "raw"),
        "success_rate",
        (
            compare("within noise", "halfcheetah", "embedding", "hand", "success_rate"),
            compare("within noise", "halfcheetah", "embedding", "hand", "success_auc"),
            compare("within noise", "halfcheetah", "raw", "hand", "success_rate"),
        ),
    ),
    _antmaze_claim(),
    Claim(
        "§6.1",
        "CPC as features: insignificant gain; CPC as reward: the best",
        "reacher_features",
        lambda folder: scores_line(folder, "reacher_features", ("features", "embedding", BASELINE), "success_auc"),
        (
            compare("within noise", "reacher_features", "features", BASELINE, "success_auc"),
            compare("better", "reacher_features", "embedding", "features", "success_auc"),
        ),
    ),
    _texture_claim(),
)
"""The paper's claims, one verdict row each (the ``verdicts`` section)."""


def _claim_row(claim: Claim, folder: Path) -> list[str]:
    """A claim's row of the verdict table; ``not run`` when its metrics, or a scheme it compares, are missing."""
    try:
        held = [check.holds(folder) for check in claim.checks]
        headline = claim.headline(folder)
    except FileNotFoundError as err:
        return [claim.where, claim.says, claim.env, "not run", f"`{err.filename}` missing", ""]
    except KeyError as err:  # an env's summary without a scheme the claim compares
        return [claim.where, claim.says, claim.env, "not run", f"scheme {err} not in a summary", ""]
    marks = " · ".join(f"{'✓' if ok else '✗'} {check.says}" for check, ok in zip(claim.checks, held))
    return [claim.where, claim.says, claim.env, f"**{judge(held)}**", headline, marks]


def verdict_table(folder: Path, claims: Sequence[Claim] = CLAIMS) -> str:
    """One row per claim of the paper: our verdict, the numbers behind it and the checks that decide it."""
    header = ["paper", "claim", "env", "verdict", "ours: headline [95 % interval]", "checks (✓ holds, ✗ does not)"]
    return table(header, (_claim_row(claim, folder) for claim in claims))
