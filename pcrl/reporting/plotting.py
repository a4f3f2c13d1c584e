"""The paper's figures, drawn with matplotlib (Agg) and written atomically as PNG."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from pcrl.analysis.geometry import DistancePairs, Fit  # noqa: E402
from pcrl.atomic import atomic_path  # noqa: E402
from pcrl.envs.maze import Maze  # noqa: E402

PALETTE = ["#1f77b4", "#d62728", "#2ca02c", "#e377c2", "#ff7f0e", "#9467bd", "#8c564b", "#17becf"]
def save(fig: plt.Figure, path: str | Path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)


def _colors(k: int) -> list[str]:
    return [PALETTE[i % len(PALETTE)] for i in range(k)]


def plot_clusters(maze: Maze, labels: np.ndarray, xy: np.ndarray, k: int, title: str, path: str | Path) -> None:
    """Maze cells coloured by cluster (left) and the t-SNE of the embeddings, same colours (right)."""
    colors = _colors(k)
    fig, (ax_maze, ax_tsne) = plt.subplots(1, 2, figsize=(9.5, 4.5))
    grid = np.full(maze.shape, -1)
    grid[maze.free_cells[:, 0], maze.free_cells[:, 1]] = labels
    ax_maze.imshow(grid, cmap=ListedColormap(["black", *colors]), vmin=-1.5, vmax=k - 0.5)
    ax_maze.scatter([maze.goal[1]], [maze.goal[0]], marker="*", s=220, c="gold", edgecolors="black", zorder=3)
    ax_maze.set_title("maze coloured by cluster (★ goal)")
    ax_maze.set_xticks([])
    ax_maze.set_yticks([])
    ax_tsne.scatter(xy[:, 0], xy[:, 1], c=[colors[i] for i in labels], s=14)
    goal = maze.index[maze.goal]
    ax_tsne.scatter(*xy[goal], marker="*", s=220, c="gold", edgecolors="black", zorder=3)
    ax_tsne.set_title("t-SNE of the embeddings")
    ax_tsne.set_xticks([])
    ax_tsne.set_yticks([])
    fig.suptitle(title)
    save(fig, path)


def plot_state_clusters(
    truth: Mapping[str, np.ndarray],
    labels: np.ndarray,
    xy: np.ndarray,
    k: int,
    title: str,
    path: str | Path,
    goal: tuple[float, float] | None = None,
    walls: Sequence[tuple[np.ndarray, np.ndarray, float]] = (),
    limits: tuple[float, float, float, float] | None = None,
) -> None:
    """Sampled states at two ground-truth coordinates (left; e.g. the pendulum's angle and angular
    velocity, or AntMaze's x, y top-down with its ``walls``: ``(centre, half sizes, yaw)`` boxes, in
    ``limits`` ``(x0, x1, y0, y1)``) and the t-SNE of their embeddings (right), both coloured by cluster."""
    colors = np.array(_colors(k))[labels]
    (x_name, x), (y_name, y) = list(truth.items())[:2]
    fig, (ax_state, ax_tsne) = plt.subplots(1, 2, figsize=(10, 4.5))
    _draw_walls(ax_state, walls)
    if limits is not None:
        ax_state.set_xlim(*limits[:2])
        ax_state.set_ylim(*limits[2:])
    ax_state.scatter(x, y, c=colors, s=6, alpha=0.6)
    if goal is not None:
        ax_state.scatter(*goal, marker="*", s=260, c="gold", edgecolors="black", zorder=3, label="goal s_g")
        ax_state.legend(loc="upper right")
    ax_state.set_xlabel(x_name)
    ax_state.set_ylabel(y_name)
    ax_state.set_title(f"states by {x_name} and {y_name}, coloured by cluster")
    ax_tsne.scatter(xy[:, 0], xy[:, 1], c=colors, s=6, alpha=0.6)
    ax_tsne.set_title("t-SNE of the embeddings")
    ax_tsne.set_xticks([])
    ax_tsne.set_yticks([])
    fig.suptitle(title)
    save(fig, path)


def _draw_walls(ax: plt.Axes, walls: Sequence[tuple[np.ndarray, np.ndarray, float]]) -> None:
    for centre, half, yaw in walls:
        corner = centre - _rotate(half, yaw)
        ax.add_patch(Rectangle(tuple(corner), 2 * half[0], 2 * half[1], angle=np.degrees(yaw), color="0.25", zorder=0))
    if len(walls):
        ax.set_aspect("equal")


def plot_maze_to_goal(maze: Maze, to_goal: np.ndarray, title: str, path: str | Path) -> None:
    """Every free cell coloured by the latent distance of its embedding to the goal cell's
    (``to_goal`` in ``maze.free_cells`` order): what the distance-shaped reward sees, walls black."""
    grid = np.full(maze.shape, np.nan)
    grid[maze.free_cells[:, 0], maze.free_cells[:, 1]] = to_goal
    fig, ax = plt.subplots(figsize=(5.6, 4.8))
    ax.set_facecolor("black")
    image = ax.imshow(grid, cmap="viridis")
    ax.scatter([maze.goal[1]], [maze.goal[0]], marker="*", s=220, c="gold", edgecolors="black", zorder=3)
    fig.colorbar(image, ax=ax, label="‖z − z_goal‖")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title)
    save(fig, path)


def plot_states_to_goal(
    truth: Mapping[str, np.ndarray],
    to_goal: np.ndarray,
    title: str,
    path: str | Path,
    goal: tuple[float, float] | None = None,
    walls: Sequence[tuple[np.ndarray, np.ndarray, float]] = (),
    limits: tuple[float, float, float, float] | None = None,
) -> None:
    """Sampled states at their first two ground-truth coordinates (AntMaze: x, y over its walls),
    coloured by the latent distance to the goal state, ``to_goal``."""
    (x_name, x), (y_name, y) = list(truth.items())[:2]
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    _draw_walls(ax, walls)
    if limits is not None:
        ax.set_xlim(*limits[:2])
        ax.set_ylim(*limits[2:])
    points = ax.scatter(x, y, c=to_goal, cmap="viridis", s=6, alpha=0.8)
    if goal is not None:
        ax.scatter(*goal, marker="*", s=260, c="gold", edgecolors="black", zorder=3)
    fig.colorbar(points, ax=ax, label="‖z − z_g‖")
    ax.set_xlabel(x_name)
    ax.set_ylabel(y_name)
    ax.set_title(title)
    save(fig, path)


def _rotate(v: np.ndarray, yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def plot_distances(
    pairs: DistancePairs,
    latent: Fit,
    euclidean: Fit,
    title: str,
    path: str | Path,
    xlabel: str = "true distance (shortest path, moves)",
    goal: tuple[DistancePairs, Sequence[Mapping[str, float]]] | None = None,
) -> None:
    """True distance against latent and against Euclidean distance, with fits; with ``goal`` (states
    paired with the goal state, and their ``goal_profile``) a third panel of the latent distance to
    the goal against the true distance to it, with the band means: what the embedding reward sees."""
    fig, axes = plt.subplots(1, 3 if goal else 2, figsize=(15 if goal else 10, 4.2))
    for ax, y, fit, name in (
        (axes[0], pairs.latent, latent, "latent L2"),
        (axes[1], pairs.euclidean, euclidean, "Euclidean"),
    ):
        ax.scatter(pairs.path, y, s=6, alpha=0.35)
        xs = np.array([pairs.path.min(), pairs.path.max()])
        ax.plot(xs, fit.slope * xs + fit.intercept, color="black", lw=2)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(f"{name} distance")
        ax.set_title(f"{name}: Spearman {fit.spearman:.2f}, Pearson {fit.pearson:.2f}")
    if goal:
        to_goal, profile = goal
        ax = axes[2]
        ax.scatter(to_goal.path, to_goal.latent, s=4, alpha=0.2)
        mids = [(band["from"] + band["to"]) / 2 for band in profile]
        ax.errorbar(mids, [b["latent_mean"] for b in profile], [b["latent_std"] for b in profile], color="black", lw=2)
        ax.set_xlabel(xlabel.replace("true distance", "true distance to the goal"))
        ax.set_ylabel("latent L2 distance to the goal state")
        ax.set_title("to the goal: band mean ± std")
    fig.suptitle(title)
    save(fig, path)


def plot_learning_curves(
    panels: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]],
    title: str,
    path: str | Path,
    colours: Mapping[str, str],
) -> None:
    """One panel per entry of ``panels`` (``{y label: curves}``, side by side), in each the mean
    over seeds with a band (its confidence interval), one line per scheme: ``curves`` is
    ``{scheme: (steps, mean, low, high)}``, in the scheme's colour."""
    fig, axes = plt.subplots(1, len(panels), figsize=(6.4 * len(panels), 4.2), squeeze=False)
    for ax, (ylabel, curves) in zip(axes.flat, panels.items()):
        for scheme, (x, mean, low, high) in curves.items():
            color = colours.get(scheme)
            ax.plot(x, mean, label=scheme, color=color, lw=2)
            ax.fill_between(x, low, high, color=color, alpha=0.2)
        ax.set_xlabel("environment steps")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend()
    if len(panels) == 1:
        axes.flat[0].set_title(title)
    else:
        fig.suptitle(title)
        fig.tight_layout()
    save(fig, path)


def plot_diagnostics(
    learners: Mapping[str, tuple[str, Mapping[str, np.ndarray]]],
    panels: Sequence[str],
    title: str,
    path: str | Path,
    colours: Mapping[str, str],
) -> None:
    """One panel per PPO diagnostic in ``panels`` against environment steps, one line per learner:
    ``{learner: (scheme, columns)}`` with ``timesteps`` among the columns. A scheme's colour; its
    second learner (the ``cluster`` scheme's) dashed. A panel no learner has is left out."""
    panels = [p for p in panels if any(p in cols for _, cols in learners.values())]
    ncols = min(4, max(1, len(panels)))
    nrows = -(-len(panels) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.6 * ncols, 2.9 * nrows), squeeze=False)
    seen: dict[str, int] = {}
    styles = ["-", "--", ":", "-."]
    for learner, (scheme, cols) in learners.items():
        style = styles[seen.get(scheme, 0) % len(styles)]
        seen[scheme] = seen.get(scheme, 0) + 1
        for ax, name in zip(axes.flat, panels):
            if name in cols:
                ax.plot(cols["timesteps"], cols[name], style, label=learner, color=colours.get(scheme), lw=1.6)
    for ax, name in zip(axes.flat, panels):
        ax.set_title(name.replace("_", " "))
        ax.set_xlabel("environment steps")
        ax.grid(alpha=0.3)
    spare = list(axes.flat)[len(panels) :]
    for ax in spare:
        ax.axis("off")
    if spare:  # the legend in the first empty cell, off the lines
        spare[0].legend(*axes.flat[0].get_legend_handles_labels(), loc="center", title="learner")
    else:
        axes.flat[0].legend(fontsize="small")
    fig.suptitle(title)
    fig.tight_layout()
    save(fig, path)


def plot_texture_examples(frames: Mapping[str, np.ndarray], held_out: str, path: str | Path) -> None:
    """A row of example frames per texture family (§6.2's backgrounds); the held-out one marked."""
    rows, cols = len(frames), max(len(f) for f in frames.values())
    fig, axes = plt.subplots(rows, cols, figsize=(1.6 * cols, 1.7 * rows), squeeze=False)
    for ax_row, (family, examples) in zip(axes, frames.items()):
        for ax, frame in zip(ax_row, examples):
            ax.imshow(frame, interpolation="nearest")
        for ax in ax_row:
            ax.set_xticks([])
            ax.set_yticks([])
        ax_row[0].set_ylabel(f"{family}\n(held out)" if family == held_out else family)
    fig.suptitle("Pendulum frames over the texture families")
    save(fig, path)


def plot_texture_clusters(
    theta: np.ndarray,
    omega: np.ndarray,
    labels: Mapping[str, Mapping[str, np.ndarray]],
    scores: Mapping[str, Mapping[str, float]],
    k: int,
    title: str,
    path: str | Path,
) -> None:
    """The paper's texture figure for each encoder (rows) and family (columns): the probe states
    drawn at the rod tip's position (radius 1 + ω/16, so that speeds spread out), coloured by the
    k-means cluster of their embeddings over that family. ``scores[encoder][family]``: the ARI
    with the held-out family, shown in the panel's title."""
    colors = np.array(_colors(k))
    encoders, families = list(labels), list(next(iter(labels.values())))
    size = (2.9 * len(families), 3.0 * len(encoders))
    fig, axes = plt.subplots(len(encoders), len(families), figsize=size, squeeze=False)
    radius = 1 + omega / 16
    for ax_row, encoder in zip(axes, encoders):
        for ax, family in zip(ax_row, families):
            ax.scatter(radius * np.sin(theta), radius * np.cos(theta), c=colors[labels[encoder][family]], s=5)
            score = scores[encoder].get(family)
            note = "" if score is None else f"\nARI with held out {score:.2f}"
            ax.set_title(f"{encoder}, {family}{note}", fontsize=9)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
    fig.suptitle(title)
    save(fig, path)
