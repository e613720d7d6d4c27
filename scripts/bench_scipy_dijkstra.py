#!/usr/bin/env python3
"""Time scipy.sparse.csgraph.dijkstra on the same 8-connected grid graph terrawatt searches.

Dev script only (never a dependency of the product). Usage:

    cargo xtask gen-grid --size 1000 --seed 1 --out target/bench/grid-1000.csv
    python3 scripts/bench_scipy_dijkstra.py target/bench/grid-1000.csv [--repeat 5]

The grid is the one `cargo bench -p terrawatt-planners --bench search` uses
(EnergyGrid::random_uniform(n, n, 1, 100, seed 1)). Edge weights follow method.md §2:
(e_a + e_b) / 2 * d, d = 1 (straight) or sqrt(2) (diagonal), cell size 1 m, all cells passable.
Prints the best and median wall time of a full single-source run from the centre cell.
"""
import argparse
import time

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra


def grid_graph(costs: np.ndarray) -> csr_matrix:
    h, w = costs.shape
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, vals = [], [], []
    for dy, dx in [(0, 1), (1, 0), (1, 1), (1, -1), (0, -1), (-1, 0), (-1, -1), (-1, 1)]:
        ys = slice(max(0, -dy), h - max(0, dy))
        xs = slice(max(0, -dx), w - max(0, dx))
        yt = slice(max(0, dy), h - max(0, -dy))
        xt = slice(max(0, dx), w - max(0, -dx))
        d = np.sqrt(2.0) if dx and dy else 1.0
        a, b = idx[ys, xs].ravel(), idx[yt, xt].ravel()
        rows.append(a)
        cols.append(b)
        vals.append(0.5 * (costs[ys, xs].ravel() + costs[yt, xt].ravel()) * d)
    return csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(h * w, h * w))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("grid", help="CSV energy grid (all cells finite)")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    costs = np.loadtxt(args.grid, delimiter=",")
    h, w = costs.shape
    g = grid_graph(costs)
    goal = (h // 2) * w + w // 2
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        dist = dijkstra(g, directed=True, indices=goal)
        times.append(time.perf_counter() - t0)
    times.sort()
    print(f"scipy {__import__('scipy').__version__} dijkstra {w}x{h} ({g.nnz} edges): "
          f"best {times[0] * 1e3:.1f} ms, median {times[len(times) // 2] * 1e3:.1f} ms; "
          f"corner cost-to-go {dist[0]:.6f}, max {dist.max():.6f}")


if __name__ == "__main__":
    main()
