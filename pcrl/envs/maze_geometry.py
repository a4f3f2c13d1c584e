"""AntMaze's maze in world coordinates: the wall boxes, free space, shortest-path distances, the
direction field of the hand-shaped reward, and the MJCF that puts the walls into MuJoCo
(:class:`MazeGeometry`; pure numpy and scipy, no simulation). :mod:`pcrl.envs.antmaze` says what
the layout, the thin walls and the direction field are.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix, identity
from scipy.sparse.csgraph import connected_components, dijkstra

from pcrl.envs.maze import Maze
from pcrl.errors import MazeError
from pcrl.walker import ANT_XML

START = "S"
"""The start cells' letter in an AntMaze layout."""

Segment = tuple[tuple[float, float], tuple[float, float]]


@dataclass(frozen=True, eq=False)
class MazeGeometry:
    """The maze in world coordinates: wall boxes, free space, path distances, direction field.

    Args:
        layout: the ASCII map (see the module doc).
        cell_size: metres per cell.
        thin_walls: ``((x0, y0), (x1, y1))`` endpoints of each thin wall, world metres.
        thin_wall_thickness: their thickness, metres.
        goal_size: side of the goal square centred at (0, 0).
        ant_radius: how far the torso centre stays from walls (free space is shrunk by it).
        resolution: grid spacing of the occupancy grid, metres.
        keep_clear: the direction field prefers to keep the torso this far from walls, metres.
        clear_cost: how much dearer a metre right at the free-space edge is for the direction field.
        start_cells: ``(row, col)`` start cells; the layout's ``S`` cells when None.

    Raises:
        MazeError: bad layout (via :meth:`pcrl.envs.maze.Maze.parse`), no start cell, a start cell in a
            wall or outside the map, a thin wall of zero length, or a start cell or the goal with no
            free space or no path to the goal.
    """

    layout: str
    cell_size: float
    thin_walls: Sequence[Segment]
    thin_wall_thickness: float
    goal_size: float
    ant_radius: float
    resolution: float
    keep_clear: float
    clear_cost: float
    start_cells: Sequence[tuple[int, int]] | None = None
    maze: Maze = field(init=False, repr=False)
    starts: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        rows = [line.strip() for line in self.layout.strip("\n").splitlines() if line.strip()]
        maze = Maze.parse("\n".join(rows).replace(START, "."))
        object.__setattr__(self, "maze", maze)
        if self.start_cells is None:
            starts = [(i, j) for i, r in enumerate(rows) for j, c in enumerate(r) if c == START]
            if not starts:
                raise MazeError("antmaze has no start cell: mark one with 'S' or give start_cells")
        else:
            starts = [(int(r), int(c)) for r, c in self.start_cells]
            if not starts:
                raise MazeError("antmaze start_cells is empty")
        for r, c in starts:
            if not maze.is_free(r, c):
                raise MazeError(f"antmaze start cell (row, col) {(r, c)} is a wall or outside the map")
        object.__setattr__(self, "starts", np.array(starts, dtype=int))
        for (x0, y0), (x1, y1) in self.thin_walls:
            if math.hypot(x1 - x0, y1 - y0) <= 0:
                raise MazeError(f"antmaze thin wall {((x0, y0), (x1, y1))} has zero length", key="thin_walls")
        reach = self.goal_distance(self.cell_center(self.starts))
        if not np.isfinite(self.goal_distance(np.zeros((1, 2))))[0]:
            raise MazeError("antmaze goal square has no free space for the ant")
        bad = np.flatnonzero(~np.isfinite(reach))
        if len(bad):
            raise MazeError(
                f"antmaze start cell (row, col) {tuple(int(v) for v in self.starts[bad[0]])} cannot reach the goal"
            )

    # Coordinates
    def cell_center(self, cells: np.ndarray) -> np.ndarray:
        """World ``(x, y)`` of cell centres ``(N, 2)`` given ``(row, col)`` ``(N, 2)``."""
        cells = np.asarray(cells, dtype=float).reshape(-1, 2)
        gr, gc = self.maze.goal
        return np.stack([(cells[:, 1] - gc) * self.cell_size, (gr - cells[:, 0]) * self.cell_size], axis=1)

    def cell_of(self, xy: np.ndarray) -> np.ndarray:
        """The ``(row, col)`` cell of world points ``(N, 2)`` (may lie outside the map)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        gr, gc = self.maze.goal
        col = np.floor(xy[:, 0] / self.cell_size + 0.5).astype(int) + gc
        row = gr - np.floor(xy[:, 1] / self.cell_size + 0.5).astype(int)
        return np.stack([row, col], axis=1)

    def in_goal(self, xy: np.ndarray) -> np.ndarray:
        """Whether each torso position ``(N, 2)`` lies in the goal square."""
        return np.all(np.abs(np.asarray(xy).reshape(-1, 2)) <= self.goal_size / 2, axis=1)

    # Walls
    @cached_property
    def boxes(self) -> list[tuple[np.ndarray, np.ndarray, float]]:
        """Every wall as ``(centre xy, half sizes (hx, hy), yaw radians)``: the wall cells (with a
        border) as few rectangles, then the thin walls.

        Runs of wall cells along a row are merged, and runs that repeat on the next rows with them,
        so a wall is a few large boxes rather than one per cell: the same solid, at a fraction of
        the simulator's collision tests (docs/design.md, AntMaze).
        """
        h, w = self.maze.shape
        out = []
        open_runs: dict[tuple[int, int], int] = {}  # (first col, last col) -> first row

        def close(run: tuple[int, int], last_row: int) -> None:
            (c0, c1), r0 = run, open_runs.pop(run)
            corners = self.cell_center(np.array([[r0, c0], [last_row, c1]]))
            out.append((corners.mean(axis=0), np.array([c1 - c0 + 1, last_row - r0 + 1]) * self.cell_size / 2, 0.0))

        for r in range(-1, h + 2):
            runs = set()
            c = -1
            while r <= h and c <= w:
                if self.maze.is_free(r, c):
                    c += 1
                    continue
                c0 = c
                while c + 1 <= w and not self.maze.is_free(r, c + 1):
                    c += 1
                runs.add((c0, c))
                c += 1
            for run in sorted(set(open_runs) - runs):
                close(run, r - 1)
            for run in runs - set(open_runs):
                open_runs[run] = r
        for (x0, y0), (x1, y1) in self.thin_walls:
            length = math.hypot(x1 - x0, y1 - y0)
            centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
            hs = np.array([length / 2 + self.thin_wall_thickness / 2, self.thin_wall_thickness / 2])
            out.append((centre, hs, math.atan2(y1 - y0, x1 - x0)))
        return out

    def wall_distance(self, xy: np.ndarray) -> np.ndarray:
        """Distance of each point ``(N, 2)`` to the nearest wall box (0 inside one)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        best = np.full(len(xy), np.inf)
        for centre, hs, yaw in self.boxes:
            c, s = math.cos(yaw), math.sin(yaw)
            d = xy - centre
            local = np.abs(np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)) - hs
            best = np.minimum(best, np.hypot(*np.maximum(local, 0).T))
        return best

    # The grid
    @cached_property
    def grid_xy(self) -> np.ndarray:
        """``(H, W, 2)`` world coordinates of the grid points, row 0 at the top (largest y)."""
        h, w = self.maze.shape
        lo = self.cell_center(np.array([[h - 1, 0]]))[0] - self.cell_size / 2
        hi = self.cell_center(np.array([[0, w - 1]]))[0] + self.cell_size / 2
        xs = np.arange(lo[0] + self.resolution / 2, hi[0], self.resolution)
        ys = np.arange(hi[1] - self.resolution / 2, lo[1], -self.resolution)
        gx, gy = np.meshgrid(xs, ys)
        return np.stack([gx, gy], axis=-1)

    @cached_property
    def free(self) -> np.ndarray:
        """``(H, W)`` occupancy grid: True where the torso centre can be (≥ ``ant_radius`` from walls)."""
        g = self.grid_xy
        return (self.wall_distance(g.reshape(-1, 2)) > self.ant_radius).reshape(g.shape[:2])

    def node_of(self, xy: np.ndarray) -> np.ndarray:
        """The nearest free grid point of each world point ``(N, 2)`` -> flat indices ``(N,)``."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        g = self.grid_xy
        x0, y0 = g[0, 0]
        col = np.clip(np.round((xy[:, 0] - x0) / self.resolution), 0, g.shape[1] - 1).astype(int)
        row = np.clip(np.round((y0 - xy[:, 1]) / self.resolution), 0, g.shape[0] - 1).astype(int)
        idx = self._nearest_free
        return np.ravel_multi_index((idx[0][row, col], idx[1][row, col]), g.shape[:2])

    @cached_property
    def _nearest_free(self) -> np.ndarray:
        _, idx = ndimage.distance_transform_edt(~self.free, return_indices=True)
        return idx

    @cached_property
    def _graph(self) -> Any:
        """8-connected free grid points; diagonals only where both side neighbours are free."""
        h, w = self.free.shape
        ids = np.arange(h * w).reshape(h, w)
        src, dst, wt = [], [], []
        for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
            a = self.free[max(0, -dr) : h - max(0, dr), max(0, -dc) : w - max(0, dc)]
            r0, c0 = max(0, -dr), max(0, -dc)
            ok = (
                self.free[r0 : r0 + a.shape[0], c0 : c0 + a.shape[1]]
                & self.free[r0 + dr : r0 + dr + a.shape[0], c0 + dc : c0 + dc + a.shape[1]]
            )
            if dr and dc:
                ok &= self.free[r0 + dr : r0 + dr + a.shape[0], c0 : c0 + a.shape[1]]
                ok &= self.free[r0 : r0 + a.shape[0], c0 + dc : c0 + dc + a.shape[1]]
            s = ids[r0 : r0 + a.shape[0], c0 : c0 + a.shape[1]][ok]
            src.append(s)
            dst.append(s + dr * w + dc)
            wt.append(np.full(len(s), self.resolution * math.hypot(dr, dc)))
        src, dst, wt = map(np.concatenate, (src, dst, wt))
        return coo_matrix((wt, (src, dst)), shape=(h * w, h * w)).tocsr()

    @cached_property
    def _clear_graph(self) -> Any:
        """:attr:`_graph` with edges near walls made dearer (``keep_clear``, ``clear_cost``)."""
        if self.keep_clear <= 0 or self.clear_cost <= 0:
            return self._graph
        clearance = self.wall_distance(self.grid_xy.reshape(-1, 2))
        penalty = 1 + self.clear_cost * np.clip(1 - clearance / self.keep_clear, 0, 1)
        g = self._graph.tocoo()
        w = g.data * (penalty[g.row] + penalty[g.col]) / 2
        return coo_matrix((w, (g.row, g.col)), shape=g.shape).tocsr()

    def _from_goal(self, graph: Any) -> np.ndarray:
        g = self.grid_xy.reshape(-1, 2)
        sources = np.flatnonzero(self.free.ravel() & self.in_goal(g))
        if len(sources) == 0:
            return np.full(self.free.shape, np.inf)
        dist = dijkstra(graph, directed=False, indices=sources, min_only=True)
        return np.where(self.free.ravel(), dist, np.inf).reshape(self.free.shape)

    @cached_property
    def goal_field(self) -> np.ndarray:
        """``(H, W)`` shortest-path distance of each grid point to the goal square (inf if walled off)."""
        return self._from_goal(self._graph)

    @cached_property
    def direction_field(self) -> np.ndarray:
        """``(H, W)`` angle (radians) of each free point's first step towards the goal.

        The step to the 8-neighbour with the smallest distance to the goal, where distance counts
        the metres within ``keep_clear`` of a wall up to ``1 + clear_cost`` times (so that the field
        keeps the ant off the walls it would stumble on, rather than hugging the shortest path's
        corners); inside the goal square, towards its centre; NaN on points that are not free or
        cannot reach the goal.
        """
        here = self._from_goal(self._clear_graph)
        d = np.pad(here, 1, constant_values=np.inf)
        h, w = self.free.shape
        best = np.full((h, w), np.inf)
        angle = np.full((h, w), np.nan)
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if dr == dc == 0:
                    continue
                nb = d[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w] + (math.hypot(dr, dc) - 1) * 1e-9
                better = nb < best
                best = np.where(better, nb, best)
                angle = np.where(better, math.atan2(-dr, dc), angle)  # rows grow downwards
        angle = np.where(np.isfinite(here) & (best < here), angle, np.nan)
        g = self.grid_xy
        at_goal = self.free & self.in_goal(g.reshape(-1, 2)).reshape(h, w)
        return np.where(at_goal, np.arctan2(-g[..., 1], -g[..., 0]), angle)

    def goal_distance(self, xy: np.ndarray) -> np.ndarray:
        """Path distance of each world point ``(N, 2)`` to the goal square (via its nearest free point)."""
        return self.goal_field.ravel()[self.node_of(xy)]

    def direction(self, xy: np.ndarray) -> np.ndarray:
        """The direction field's angle at each world point ``(N, 2)`` (its nearest free point)."""
        return self.direction_field.ravel()[self.node_of(xy)]

    def path_distance(self, xy_a: np.ndarray, xy_b: np.ndarray) -> np.ndarray:
        """Shortest-path distances over free space between point pairs ``(N, 2)``, ``(N, 2)`` -> ``(N,)``."""
        a, b = self.node_of(xy_a), self.node_of(xy_b)
        out = np.empty(len(a))
        for src in np.unique(a):
            rows = a == src
            out[rows] = dijkstra(self._graph, directed=False, indices=int(src))[b[rows]]
        return out

    def regions(self, xy: np.ndarray, labels: np.ndarray, k: int) -> list[int]:
        """How many connected pieces of free space each label ``0..k-1`` of the states at world points
        ``xy (N, 2)`` covers (0 for a label no state has).

        Every free grid point takes the label of the nearest state along free space, then the
        majority label within the ant's size (2 × ``ant_radius``, along free space): sampled states
        are sparse, and a lone state of one cluster among another's would otherwise count as a piece.
        Pieces smaller than the ant's square are not counted, for the same reason.
        """
        graph, free = self._graph, np.flatnonzero(self.free.ravel())
        nodes, first = np.unique(self.node_of(xy), return_index=True)
        reach, _, nearest = dijkstra(
            graph, directed=False, indices=nodes, min_only=True, return_predecessors=True
        )
        label_at = np.full(graph.shape[0], -1)
        label_at[nodes] = np.asarray(labels)[first]
        seen = np.flatnonzero(np.isfinite(reach) & (nearest >= 0))
        votes = np.zeros((graph.shape[0], k))
        votes[seen, label_at[nearest[seen]]] = 1
        step = (graph > 0).astype(float) + identity(graph.shape[0])
        size = 2 * self.ant_radius
        for _ in range(max(1, round(size / self.resolution))):
            votes = step @ votes
        label = np.where(votes.sum(axis=1) > 0, votes.argmax(axis=1), -1)
        smallest = size**2 / self.resolution**2  # grid points in the ant's square
        pieces = []
        for c in range(k):
            points = free[label[free] == c]
            _, piece = connected_components(graph[points][:, points], directed=False)
            pieces.append(int((np.bincount(piece) >= smallest).sum()) if len(points) else 0)
        return pieces

    def hand_reward(self, xy: np.ndarray, next_xy: np.ndarray) -> np.ndarray:
        """Progress along the direction field at the start point, ``(N,)`` (see the module doc)."""
        theta = np.nan_to_num(self.direction(xy))
        d = np.asarray(next_xy).reshape(-1, 2) - np.asarray(xy).reshape(-1, 2)
        return d[:, 0] * np.cos(theta) + d[:, 1] * np.sin(theta)

    # MuJoCo
    def mjcf(self, wall_height: float) -> str:
        """Gymnasium's ``ant.xml`` with every wall added as a colliding box geom of the world body."""
        root = ET.fromstring(ANT_XML.read_text())
        world = root.find("worldbody")
        assert world is not None
        for k, (centre, hs, yaw) in enumerate(self.boxes):
            ET.SubElement(
                world,
                "geom",
                name=f"wall_{k}",
                type="box",
                pos=f"{centre[0]:.6g} {centre[1]:.6g} {wall_height / 2:.6g}",
                size=f"{hs[0]:.6g} {hs[1]:.6g} {wall_height / 2:.6g}",
                euler=f"0 0 {math.degrees(yaw):.6g}",  # ant.xml's compiler uses degrees
                contype="1",
                conaffinity="1",
                condim="3",
                rgba="0.7 0.5 0.3 1" if k < len(self.boxes) - len(self.thin_walls) else "0.9 0.2 0.2 1",
            )
        return ET.tostring(root, encoding="unicode")
