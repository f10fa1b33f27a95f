#!/usr/bin/env python3
"""A seeded MovingAI scenario for a map that has none, written as the peers' files were.

    python3 scripts/gen-scen.py MAP ROWS SEED > OUT.scen

The rows pair 2 x ROWS distinct cells of the map's largest 4-connected passable component,
drawn by Python's seeded generator (random.Random(SEED).sample): row i starts on cell i and
ends on cell ROWS + i. Columns: bucket (the distance // 4), the map's file name, width,
height, start x, start y, goal x, goal y, and the 4-connected breadth-first distance (not
MovingAI's octile length). An instance uses the first N rows.
"""

import collections
import os
import random
import sys


def read_map(path):
    with open(path) as f:
        lines = [line.rstrip("\n") for line in f]
    height = int(next(l for l in lines if l.startswith("height")).split()[1])
    width = int(next(l for l in lines if l.startswith("width")).split()[1])
    rows = lines[lines.index("map") + 1:][:height]
    free = {(x, y) for y, row in enumerate(rows) for x, ch in enumerate(row[:width]) if ch in ".G"}
    return width, height, free


def bfs(free, start):
    dist = {start: 0}
    queue = collections.deque([start])
    while queue:
        x, y = queue.popleft()
        for n in ((x, y - 1), (x + 1, y), (x, y + 1), (x - 1, y)):
            if n in free and n not in dist:
                dist[n] = dist[(x, y)] + 1
                queue.append(n)
    return dist


def main():
    if len(sys.argv) != 4:
        sys.exit(__doc__.strip().splitlines()[2].strip())
    path, rows, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    width, height, free = read_map(path)
    # The largest component (ties: the one holding the first cell in row-major order).
    seen, best = set(), []
    for cell in sorted(free, key=lambda c: (c[1], c[0])):
        if cell not in seen:
            part = bfs(free, cell)
            seen.update(part)
            if len(part) > len(best):
                best = sorted(part, key=lambda c: (c[1], c[0]))
    if 2 * rows > len(best):
        sys.exit(f"gen-scen: {rows} rows need {2 * rows} cells, the largest component has {len(best)}")
    cells = random.Random(seed).sample(best, 2 * rows)
    name = os.path.basename(path)
    out = ["version 1"]
    for i in range(rows):
        (sx, sy), (gx, gy) = cells[i], cells[rows + i]
        d = bfs(free, (sx, sy))[(gx, gy)]
        out.append(f"{d // 4}\t{name}\t{width}\t{height}\t{sx}\t{sy}\t{gx}\t{gy}\t{d}")
    print("\n".join(out))


if __name__ == "__main__":
    main()
