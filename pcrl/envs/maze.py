"""ASCII maze layouts: parsing, validation and shortest-path distances.

A layout is a block of text, one line per row:

- ``#`` wall
- ``.`` free cell
- ``G`` the goal (a free cell; exactly one per maze)

Cells outside the rectangle count as walls. Every free cell must be reachable
from every other one, otherwise a random spawn could make the task unsolvable.

>>> maze = Maze.parse("#####\\n#..G#\\n#####")
>>> maze.goal, maze.n_free
((1, 3), 3)
>>> int(maze.path_lengths()[maze.index[(1, 1)], maze.index[(1, 3)]])
2
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, shortest_path

from pcrl.errors import MazeError

WALL, FREE, GOAL = "#", ".", "G"
MOVES: tuple[tuple[int, int], ...] = ((-1, 0), (0, 1), (1, 0), (0, -1))  # up, right, down, left


@dataclass(frozen=True)
class Maze:
    """A validated grid maze.

    Attributes:
        walls: ``(H, W)`` bool array, True where a wall stands.
        goal: ``(row, col)`` of the goal cell.
        free_cells: ``(N, 2)`` int array of every free cell (goal included), row-major order.
        index: maps a free cell ``(row, col)`` to its row in ``free_cells``.
    """

    walls: np.ndarray
    goal: tuple[int, int]
    free_cells: np.ndarray = field(repr=False)
    index: dict[tuple[int, int], int] = field(repr=False)

    @classmethod
    def parse(cls, text: str) -> Maze:
        """Parses and validates an ASCII layout.

        Raises:
            MazeError: not rectangular, unknown characters, not exactly one goal, or free cells
                that cannot reach each other.
        """
        rows = [line.strip() for line in text.strip("\n").splitlines() if line.strip()]
        if not rows:
            raise MazeError("maze is empty")
        widths = {len(r) for r in rows}
        if len(widths) != 1:
            raise MazeError(f"maze is not rectangular: row widths {sorted(widths)}")
        bad = sorted({c for r in rows for c in r} - {WALL, FREE, GOAL})
        if bad:
            raise MazeError(f"maze has unknown characters {bad}; use '#' wall, '.' free, 'G' goal")
        goals = [(i, j) for i, r in enumerate(rows) for j, c in enumerate(r) if c == GOAL]
        if len(goals) != 1:
            raise MazeError(f"maze must have exactly one goal 'G', found {len(goals)}")
        walls = np.array([[c == WALL for c in r] for r in rows], dtype=bool)
        free_cells = np.argwhere(~walls)
        if len(free_cells) < 2:
            raise MazeError("maze needs at least one free cell besides the goal")
        index = {(int(i), int(j)): k for k, (i, j) in enumerate(free_cells)}
        maze = cls(walls=walls, goal=goals[0], free_cells=free_cells, index=index)
        n_parts, labels = connected_components(maze.adjacency, directed=False)
        if n_parts > 1:
            cut_off = free_cells[labels != labels[index[maze.goal]]]
            raise MazeError(
                f"maze has {n_parts} disconnected regions: cell (row, col) {tuple(int(v) for v in cut_off[0])} "
                "cannot reach the goal"
            )
        return maze

    @cached_property
    def flat_index(self) -> np.ndarray:
        """``(H * W,)``: the free-cell index of each cell in row-major order (-1 for a wall)."""
        out = np.full(self.walls.size, -1, dtype=np.int64)
        out[np.ravel_multi_index(tuple(self.free_cells.T), self.shape)] = np.arange(self.n_free)
        return out

    @property
    def shape(self) -> tuple[int, int]:
        return self.walls.shape  # type: ignore[return-value]

    @property
    def n_free(self) -> int:
        return len(self.free_cells)

    def is_free(self, row: int, col: int) -> bool:
        h, w = self.shape
        return 0 <= row < h and 0 <= col < w and not self.walls[row, col]

    def step(self, cell: tuple[int, int], action: int) -> tuple[int, int]:
        """The cell reached by one move; walls and the border block the move."""
        dr, dc = MOVES[action]
        nxt = (cell[0] + dr, cell[1] + dc)
        return nxt if self.is_free(*nxt) else cell

    def pieces(self, cells: np.ndarray) -> np.ndarray:
        """For cells ``(M,)`` (indices into ``free_cells``), the id 0, 1, ... of the connected piece of
        the maze each belongs to, moving through those cells only."""
        return connected_components(self.adjacency[cells][:, cells], directed=False)[1]

    def regions(self, labels: np.ndarray, k: int) -> list[int]:
        """How many connected pieces of the maze each label ``0..k-1`` of the free cells covers
        (``labels[i]`` labels ``free_cells[i]``; 0 for a label no cell has)."""
        counts = []
        for label in range(k):
            cells = np.flatnonzero(labels == label)
            counts.append(int(self.pieces(cells).max()) + 1 if len(cells) else 0)
        return counts

    def cut_to_goal_piece(self, labels: np.ndarray, k: int) -> np.ndarray:
        """``labels`` (of ``free_cells``, values < ``k``) with the goal's label kept only on the piece
        of the maze that holds the goal: its other pieces get labels of their own, k, k + 1, ..."""
        goal_label = labels[self.index[self.goal]]
        same = np.flatnonzero(labels == goal_label)
        piece = self.pieces(same)
        goal_piece = piece[np.searchsorted(same, self.index[self.goal])]
        out = labels.copy()
        far = piece != goal_piece
        out[same[far]] = k + np.unique(piece[far], return_inverse=True)[1]
        return out

    @cached_property
    def adjacency(self):  # scipy sparse matrix, (N, N)
        src, dst = [], []
        for k, (i, j) in enumerate(self.free_cells):
            for dr, dc in MOVES[1:3]:  # right and down: each edge once
                nb = self.index.get((int(i + dr), int(j + dc)))
                if nb is not None:
                    src.append(k)
                    dst.append(nb)
        n = self.n_free
        return coo_matrix((np.ones(len(src)), (src, dst)), shape=(n, n)).tocsr()

    def path_lengths(self) -> np.ndarray:
        """All-pairs shortest-path lengths (in moves) between free cells, ``(N, N)`` float."""
        return shortest_path(self.adjacency, method="D", directed=False, unweighted=True)
