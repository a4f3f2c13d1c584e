"""Pendulum frames over procedural backgrounds (paper §6.2, "texture agnostic predictive coding").

Four texture families, each drawn from seeded noise (no image files): ``bricks``, ``sand`` and
``cloth`` (the paper's training backgrounds) and ``wood`` (its held-out one). Every call to
:func:`make_texture` with a new generator gives a new instance of the family: other brick sizes and
colours, other grain, other rings. :func:`render` draws the pendulum's rod over backgrounds, batched
in numpy: an anti-aliased capsule from the pivot, in one colour that no family uses.

>>> rng = np.random.default_rng(0)
>>> backgrounds = np.stack([make_texture(name, 64, rng) for name in FAMILIES])
>>> frames = render(np.array([0.0, 1.0, 2.0, 3.0]), backgrounds)
>>> frames.shape, frames.dtype
((4, 64, 64, 3), dtype('uint8'))
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from pcrl.envs.pendulum import Pendulum
from pcrl.envs.task import angle_of

ROD_COLOUR = np.array([40.0, 90.0, 235.0])
"""The rod's RGB: a saturated blue, far from every family's colours."""
PIVOT_COLOUR = np.array([20.0, 20.0, 20.0])
ROD_LENGTH = 0.38
"""Pivot to tip, as a share of the frame's side."""
ROD_WIDTH = 0.07
"""The rod's thickness, as a share of the frame's side."""


def _smooth(rng: np.random.Generator, size: int, cells: int) -> np.ndarray:
    """Value noise in [0, 1]: a ``cells`` × ``cells`` random grid, bilinearly upsampled to ``size``."""
    grid = rng.random((cells + 1, cells + 1))
    x = np.linspace(0, cells, size, endpoint=False)
    i = x.astype(int)
    f = x - i
    rows = grid[i] * (1 - f)[:, None] + grid[i + 1] * f[:, None]
    return rows[:, i] * (1 - f) + rows[:, i + 1] * f


def _jitter(rng: np.random.Generator, colour: tuple[float, float, float], spread: float) -> np.ndarray:
    return np.asarray(colour) * rng.uniform(1 - spread, 1 + spread, 3)


def bricks(rng: np.random.Generator, size: int) -> np.ndarray:
    """Running-bond bricks with mortar joints; each brick's colour varies a little."""
    height = int(rng.integers(size // 10, size // 6 + 1))
    width = int(rng.integers(2 * height, 3 * height + 1))
    joint = max(1, size // 40)
    y, x = np.mgrid[:size, :size] + rng.integers(0, size, 2)[:, None, None]
    row = y // height
    shifted = x + (row % 2) * (width // 2)
    column = shifted // width
    mortar = (y % height < joint) | (shifted % width < joint)
    base = _jitter(rng, (165.0, 70.0, 45.0), 0.15)
    shades = rng.uniform(0.75, 1.2, (row.max() + 1, column.max() + 1))
    image = base * shades[row, column][..., None]
    image = np.where(mortar[..., None], _jitter(rng, (185.0, 180.0, 170.0), 0.05), image)
    return image + rng.normal(0, 8, (size, size, 1))


def sand(rng: np.random.Generator, size: int) -> np.ndarray:
    """Beige grains over slow dunes."""
    dunes = _smooth(rng, size, int(rng.integers(3, 7)))[..., None]
    base = _jitter(rng, (210.0, 185.0, 140.0), 0.06)
    return base * (0.85 + 0.25 * dunes) + rng.normal(0, 14, (size, size, 1))


def cloth(rng: np.random.Generator, size: int) -> np.ndarray:
    """A plain weave of two thread colours, with a faint plaid of wider bands."""
    thread = int(rng.integers(1, 3))
    y, x = np.mgrid[:size, :size]
    weave = ((x // thread + y // thread) % 2)[..., None]
    warp, weft = _jitter(rng, (70.0, 125.0, 80.0), 0.15), _jitter(rng, (120.0, 165.0, 110.0), 0.15)
    period = rng.uniform(size / 6, size / 3)
    plaid = 0.9 + 0.1 * np.sin(2 * np.pi * x / period)[..., None] * np.sin(2 * np.pi * y / period)[..., None]
    return np.where(weave, warp, weft) * plaid + rng.normal(0, 6, (size, size, 1))


def wood(rng: np.random.Generator, size: int) -> np.ndarray:
    """Growth rings around a centre outside the frame, bent by noise, with streaks of grain."""
    y, x = np.mgrid[:size, :size].astype(float)
    angle = rng.uniform(0, 2 * np.pi)
    cx, cy = size / 2 + 2 * size * np.cos(angle), size / 2 + 2 * size * np.sin(angle)
    radius = np.hypot(x - cx, y - cy) + 6 * _smooth(rng, size, 4)
    rings = 0.5 + 0.5 * np.sin(2 * np.pi * radius / rng.uniform(4, 9))[..., None]
    dark, light = _jitter(rng, (115.0, 70.0, 35.0), 0.1), _jitter(rng, (195.0, 140.0, 80.0), 0.1)
    grain = rng.normal(0, 10, (size, 1, 1)) if abs(np.cos(angle)) > 0.7 else rng.normal(0, 10, (1, size, 1))
    return dark + (light - dark) * rings + grain + rng.normal(0, 4, (size, size, 1))


FAMILIES: dict[str, Callable[[np.random.Generator, int], np.ndarray]] = {
    "bricks": bricks,
    "sand": sand,
    "cloth": cloth,
    "wood": wood,
}
"""Every texture family by name, in a fixed order (a family's index is its ``texture`` truth field)."""


def make_texture(name: str, size: int, rng: np.random.Generator) -> np.ndarray:
    """A new ``(size, size, 3)`` uint8 instance of texture family ``name``, drawn from ``rng``."""
    return np.clip(FAMILIES[name](rng, size), 0, 255).astype(np.uint8)


def render(theta: np.ndarray, backgrounds: np.ndarray) -> np.ndarray:
    """Frames ``(N, S, S, 3)`` uint8 of the rod at angles ``theta (N,)`` (0 upright, as Pendulum-v1)
    over ``backgrounds (N, S, S, 3)``: an anti-aliased capsule from the frame's centre, and the pivot."""
    n, size = len(theta), backgrounds.shape[1]
    centre = (size - 1) / 2
    length = ROD_LENGTH * size  # θ counter-clockwise from upright, as Pendulum-v1's renderer draws it
    tip = np.stack([centre - length * np.sin(theta), centre - length * np.cos(theta)], axis=1)
    y, x = np.mgrid[:size, :size].astype(np.float32)
    px, py = x[None] - centre, y[None] - centre  # (1, S, S) from the pivot
    dx, dy = (tip[:, 0] - centre)[:, None, None], (tip[:, 1] - centre)[:, None, None]
    along = np.clip((px * dx + py * dy) / (dx**2 + dy**2), 0, 1)
    distance = np.hypot(px - along * dx, py - along * dy)
    rod = np.clip(ROD_WIDTH * size / 2 + 0.5 - distance, 0, 1)[..., None]
    pivot = np.clip(ROD_WIDTH * size / 3 + 0.5 - np.hypot(px, py), 0, 1)[..., None]
    frames = backgrounds * (1 - rod) + ROD_COLOUR * rod
    frames = frames * (1 - pivot) + PIVOT_COLOUR * pivot
    assert frames.shape == (n, size, size, 3)
    return np.rint(frames).astype(np.uint8)


TRUTH = {"theta": "float32", "omega": "float32", "texture": "int32"}
"""What a collected frame's ground truth holds, with its Parquet types."""


class TexturedPendulum(gym.Wrapper):
    """Pendulum seen through RGB frames over a textured background.

    ## Observation
    ``Box(0, 255, (S, S, 3), uint8)``: the rod at the pendulum's angle over this episode's background
    (:func:`render`). The frame shows θ, not ω.

    ## Action, reward, start state, episode end
    The wrapped :class:`pcrl.envs.Pendulum` task's.

    ## Background
    Each ``reset`` draws one of ``families`` and a fresh instance of it (:func:`make_texture`)
    from the wrapper's own generator, seeded by ``reset(seed=...)``; the episode keeps it.

    ## Info
    The task's (``theta``, ``omega``, ``is_success``) and ``texture``: the family's index in
    :data:`FAMILIES`.

    >>> from pcrl.envs.pendulum import Pendulum
    >>> env = TexturedPendulum(Pendulum(max_steps=10), ["sand"], size=32)
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape, obs.dtype, info["texture"]
    ((32, 32, 3), dtype('uint8'), 1)
    """

    def __init__(self, task: Pendulum, families: Sequence[str], size: int) -> None:
        super().__init__(task)
        unknown = [f for f in families if f not in FAMILIES]
        if unknown or not families:
            raise ValueError(f"TexturedPendulum: families {list(families)}; choose from {', '.join(FAMILIES)}")
        self.families, self.size = list(families), size
        self.observation_space = gym.spaces.Box(0, 255, (size, size, 3), np.uint8)
        self._rng = np.random.default_rng()
        self._background = np.zeros((size, size, 3), np.uint8)
        self._family = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        obs, info = self.env.reset(seed=seed, options=options)
        if seed is not None:
            self._rng = np.random.default_rng([seed, 1])  # apart from the task's own stream
        name = self.families[int(self._rng.integers(len(self.families)))]
        self._family = list(FAMILIES).index(name)
        self._background = make_texture(name, self.size, self._rng)
        return self._frame(obs), {**info, "texture": self._family}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self._frame(obs), reward, terminated, truncated, {**info, "texture": self._family}

    def unwrapped_background(self) -> np.ndarray:
        """This episode's background ``(S, S, 3)`` without the rod."""
        return self._background

    def _frame(self, obs: np.ndarray) -> np.ndarray:
        return render(angle_of(obs[None, 0], obs[None, 1]), self._background[None])[0]
