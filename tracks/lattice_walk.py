"""Self-avoiding walks of cells on a lattice: the corridors `tracks.generate` lays out, with
their staircases of one-cell steps and their dead-end branches at T junctions.

Every draw comes from the generator passed in, in a fixed order: the same generator state
gives the same walk.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from symnav.tracks.corridor import _DIRECTIONS, Cell

STAIR_CHANCE = 0.35  # with steps: chance that the walk tries a staircase before a run
STAIR_STEPS = (2, 3)  # steps in one staircase (fewer when fewer are left to place)
BRANCH_CELLS = (2, 4)  # cells in a dead-end branch (fewer only where no junction has room)


def walk(
    rng: np.random.Generator,
    cols: int,
    rows: int,
    length: int,
    min_run: int,
    max_run: int,
    steps: int = 0,
) -> list[Cell] | None:
    """A self-avoiding walk of straight runs, at least `length` cells, or None when stuck.

    With `steps`, exactly that many one-cell steps (a one-cell leg to the side, then a one-cell
    leg on in the old heading) are inserted, in staircases of STAIR_STEPS steps that each follow
    a straight run and are followed by one; they count towards `length`, and past it every run
    is tried as a staircase first. Without, no random number is drawn for them.

    Longer than 80 lines: one loop holds every draw of the walk, in the order that fixes each
    generated track; split up, that order would be spread over several functions."""
    edge = int(rng.integers(4))  # which side of the lattice the start lies on
    if edge in (0, 2):
        start = (0 if edge == 0 else cols - 1, int(rng.integers(rows)))
        heading = 0 if edge == 0 else 2
    else:
        start = (int(rng.integers(cols)), 0 if edge == 1 else rows - 1)
        heading = 1 if edge == 1 else 3
    path = [start]
    visited = {start}
    runs: list[tuple[int, int]] = []  # (heading, cells added) so a run can be undone
    stairs: list[bool] = []  # whether each run is a staircase
    placed_steps = 0
    turns = [0, 0]  # left, right
    budget = 50 * length
    while len(path) < length or placed_steps < steps or (stairs and stairs[-1]):
        budget -= 1
        if budget < 0:
            return None
        if (
            runs
            and placed_steps < steps
            and not stairs[-1]
            and (len(path) >= length or rng.random() < STAIR_CHANCE)
        ):
            n = min(steps - placed_steps, int(rng.integers(STAIR_STEPS[0], STAIR_STEPS[1] + 1)))
            cells = _staircase(path[-1], heading, 1 if rng.random() < 0.5 else -1, n)
            if all(0 <= x < cols and 0 <= y < rows and (x, y) not in visited for x, y in cells):
                path.extend(cells)
                visited.update(cells)
                runs.append((heading, len(cells)))
                stairs.append(True)
                placed_steps += n
                continue
        if runs:
            # Prefer the way we have turned less, so turns go both ways.
            right_first = rng.random() < (turns[0] + 1) / (turns[0] + turns[1] + 2)
            ways = [1, -1] if right_first else [-1, 1]
            options = [(heading + w) % 4 for w in ways]
        else:
            options = [heading]
        placed = False
        for h in options:
            run = int(rng.integers(min_run, max_run + 1))
            dc, dr = _DIRECTIONS[h]
            c, r = path[-1]
            cells = [(c + dc * k, r + dr * k) for k in range(1, run + 1)]
            if all(0 <= x < cols and 0 <= y < rows and (x, y) not in visited for x, y in cells):
                if runs:
                    turns[0 if (h - heading) % 4 == 3 else 1] += 1
                path.extend(cells)
                visited.update(cells)
                runs.append((heading, run))
                stairs.append(False)
                heading = h
                placed = True
                break
        if not placed:
            if len(runs) <= 1:
                return None
            previous, run = runs.pop()
            for cell in path[-run:]:
                visited.discard(cell)
            del path[-run:]
            if stairs.pop():
                placed_steps -= run // 2
            elif runs:
                turns[0 if (heading - previous) % 4 == 3 else 1] -= 1
            heading = previous
    return path


def _staircase(cell: Cell, heading: int, way: int, n: int) -> list[Cell]:
    """The 2 n cells of n steps from `cell`: one cell to the side `way` (+1 right, -1 left of
    `heading`), one cell on along `heading`, and so on; the walk leaves it with its heading."""
    (fc, fr), (sc, sr) = _DIRECTIONS[heading], _DIRECTIONS[(heading + way) % 4]
    c, r = cell
    cells = []
    for _ in range(n):
        c, r = c + sc, r + sr
        cells.append((c, r))
        c, r = c + fc, r + fr
        cells.append((c, r))
    return cells


def turns(path: Sequence[Cell]) -> tuple[int, int]:
    """Number of (left, right) turns along a path."""
    left = right = 0
    for a, b, c in zip(path, path[1:], path[2:]):
        cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
        left += cross < 0
        right += cross > 0
    return left, right


def branches(
    rng: np.random.Generator, path: Sequence[Cell], cols: int, rows: int, count: int
) -> list[list[Cell]] | None:
    """`count` dead-end side corridors, each [junction, first cell, ..., dead end], or None when
    the path has too few junctions with room.

    A junction is a turn cell of `path` between two straight legs of at least two cells each (so
    never the start, the goal or a staircase cell), and holds one branch. The branch leaves on the
    side opposite the one the path turns to, so a car arriving at the junction faces a wall with
    an opening on either side (a T). It runs BRANCH_CELLS cells through unused cells: straight
    for two or more, then perhaps around one corner. A branch of one cell is taken only when no
    free junction has room for two. Branch cells are used once, so the corridor stays a tree:
    the only way to the goal is `path`."""
    junctions = [
        k
        for k in range(2, len(path) - 2)
        if _step(path[k - 2], path[k - 1]) == _step(path[k - 1], path[k])
        and _step(path[k], path[k + 1]) == _step(path[k + 1], path[k + 2])
        and _step(path[k - 1], path[k]) != _step(path[k], path[k + 1])
    ]
    used = set(path)
    branches: list[list[Cell]] = []
    for _ in range(count):
        best: tuple[int, list[Cell]] | None = None  # (junction, cells) of a one-cell branch
        for i in rng.permutation(len(junctions)):
            k = junctions[int(i)]
            cells = _branch_cells(rng, path[k], _step(path[k], path[k + 1]), cols, rows, used)
            if len(cells) >= 2 or (cells and best is None):
                best = (k, cells)
                if len(cells) >= 2:
                    break
        if best is None:
            return None
        k, cells = best
        junctions.remove(k)
        used.update(cells)
        branches.append([path[k], *cells])
    return branches


def _step(a: Cell, b: Cell) -> Cell:
    return (b[0] - a[0], b[1] - a[1])


def _branch_cells(
    rng: np.random.Generator, junction: Cell, out: Cell, cols: int, rows: int, used: set[Cell]
) -> list[Cell]:
    """The free cells of a branch from `junction` away from the path's way `out`, cut short at
    the first cell that is used or off the lattice."""
    length = int(rng.integers(BRANCH_CELLS[0], BRANCH_CELLS[1] + 1))
    straight = int(rng.integers(2, length + 1))
    (dc, dr), way = (-out[0], -out[1]), 1 if rng.random() < 0.5 else -1
    c, r = junction
    cells: list[Cell] = []
    for n in range(length):
        if n == straight:  # around a corner, to the right (+1) or left (-1) of the way so far
            dc, dr = -way * dr, way * dc
        c, r = c + dc, r + dr
        if not (0 <= c < cols and 0 <= r < rows) or (c, r) in used:
            break
        cells.append((c, r))
    return cells
