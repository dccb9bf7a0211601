"""Maps (docs/model.md §1): ASCII rows parsed into a Grid, obstacle clusters, reachability.

A map is text, one row per grid row, top row first: `.` free, `#` obstacle, `S` start, `G`
goal. `parse_map` is the one place a map is checked (rectangular, known characters, exactly
one S and one G, G reachable from S); every failure is a ConfigError naming the source.
Coordinates are 1-based (x = column, y = row, down is +y).
"""
from __future__ import annotations

import os
import stat
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigError

MAP_CHARS = set(".#SG")


@dataclass(frozen=True)
class Grid:
    """A parsed map (docs/model.md §1). Coordinates are 1-based (x, y)."""

    rows: tuple[str, ...]
    obstacle: np.ndarray  # (H, W) bool
    labels: np.ndarray  # (H, W) int: 8-connected cluster id, -1 on free cells
    start: tuple[int, int]
    goal: tuple[int, int]

    @property
    def height(self) -> int:
        return self.obstacle.shape[0]

    @property
    def width(self) -> int:
        return self.obstacle.shape[1]

    @property
    def n_clusters(self) -> int:
        return int(self.labels.max()) + 1

    def pos(self, x: int, y: int) -> int:
        """The position index p of cell (x, y)."""
        return (y - 1) * self.width + (x - 1)

    def xy(self, p: int) -> tuple[int, int]:
        """The cell (x, y) of position index p."""
        return p % self.width + 1, p // self.width + 1


def load_map_file(path: str | Path, max_bytes: int | None = None) -> list[str]:
    """Read an ASCII map file (UTF-8, an optional BOM; LF, CRLF or CR line ends); blank
    lines at the ends are ignored. ConfigError for anything but a regular file of at most
    `max_bytes` bytes of UTF-8 text."""
    p = Path(path).expanduser()
    name = repr(str(p))
    try:
        if not stat.S_ISREG(os.stat(p).st_mode):  # /dev/zero, a FIFO, a directory
            raise ConfigError(f"setup.path: map file {name} is not a regular file")
        with open(p, "rb") as f:
            data = f.read(max_bytes + 1 if max_bytes is not None else -1)
    except FileNotFoundError:
        raise ConfigError(f"setup.path: map file {name} does not exist") from None
    except ConfigError:
        raise
    except (OSError, ValueError) as e:  # ValueError: a NUL in the path
        why = getattr(e, "strerror", None) or e.__class__.__name__
        raise ConfigError(f"setup.path: cannot read map file {name} ({why})") from None
    if max_bytes is not None and len(data) > max_bytes:
        raise ConfigError(f"setup.path: map file {name} is larger than any map within "
                          f"limits.map_side can be (over {max_bytes} bytes)")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise ConfigError(f"setup.path: cannot read map file {name}: not UTF-8 text (byte "
                          f"0x{data[e.start]:02x} at offset {e.start})") from None
    text = text.replace("\r\n", "\n").replace("\r", "\n")
    return text.strip("\n").split("\n")


def parse_map(rows: list[str] | tuple[str, ...], source: str = "setup.map") -> Grid:
    """Validate an ASCII map (docs/model.md §1, §9) and return its Grid, or raise ConfigError."""
    rows = [str(r) for r in rows]
    if not rows or not rows[0]:
        raise ConfigError(f"{source}: the map is empty")
    width = len(rows[0])
    for i, r in enumerate(rows, 1):
        if len(r) != width:
            raise ConfigError(f"{source}: the map is not rectangular (row {i} has {len(r)} "
                              f"cells, row 1 has {width})")
        bad = sorted(set(r) - MAP_CHARS)
        if bad:
            raise ConfigError(f"{source}: unknown character {bad[0]!r} in row {i} "
                              "(use . # S G)")
    text = "".join(rows)
    for ch, what in (("S", "start"), ("G", "goal")):
        if text.count(ch) != 1:
            raise ConfigError(f"{source}: needs exactly one {ch} ({what}), found {text.count(ch)}")
    grid = np.array([list(r) for r in rows])
    obstacle = grid == "#"
    sy, sx = np.argwhere(grid == "S")[0]
    gy, gx = np.argwhere(grid == "G")[0]
    g = Grid(tuple(rows), obstacle, clusters(obstacle), (int(sx) + 1, int(sy) + 1),
             (int(gx) + 1, int(gy) + 1))
    if not goal_reachable(g):
        raise ConfigError(f"{source}: no path from S to G (obstacles enclose one of them)")
    return g


def clusters(obstacle: np.ndarray) -> np.ndarray:
    """Label the 8-connected components of obstacle cells (docs/model.md §1), in reading order."""
    h, w = obstacle.shape
    labels = np.full((h, w), -1, dtype=np.int64)
    n = 0
    for y0, x0 in np.argwhere(obstacle):
        if labels[y0, x0] >= 0:
            continue
        labels[y0, x0] = n
        todo = deque([(y0, x0)])
        while todo:
            y, x = todo.popleft()
            for dy in (-1, 0, 1):
                for dx in (-1, 0, 1):
                    yy, xx = y + dy, x + dx
                    if 0 <= yy < h and 0 <= xx < w and obstacle[yy, xx] and labels[yy, xx] < 0:
                        labels[yy, xx] = n
                        todo.append((yy, xx))
        n += 1
    return labels


def goal_reachable(g: Grid) -> bool:
    """G is reachable iff an 8-connected path of free cells joins S and G: at speed 1 the
    agent can step to any of its 8 neighbours and stop (docs/model.md §2)."""
    h, w = g.obstacle.shape
    seen = np.zeros((h, w), bool)
    sx, sy = g.start
    todo = deque([(sy - 1, sx - 1)])
    seen[sy - 1, sx - 1] = True
    while todo:
        y, x = todo.popleft()
        if (x + 1, y + 1) == g.goal:
            return True
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                yy, xx = y + dy, x + dx
                if 0 <= yy < h and 0 <= xx < w and not g.obstacle[yy, xx] and not seen[yy, xx]:
                    seen[yy, xx] = True
                    todo.append((yy, xx))
    return False
