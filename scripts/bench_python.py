#!/usr/bin/env python3
"""The Python package's overhead on `terrawatt.plan` (docs/benchmarks.md, "The Python package").

Times `terrawatt.plan` corner to corner on the benchmark grid (`cargo xtask gen-grid --size 1000
--out grid.npy`, the grid of the Rust bench `from_array_then/dijkstra_1000`, which does the same
work in Rust: the graph from the array, then Dijkstra), the per-call constant on a 3×3 grid, and
the numpy memory a call allocates (tracemalloc) for float64 C and Fortran input (expected 0: read
in place) and for float32 (one conversion).

    python scripts/bench_python.py GRID.npy [--repeat N]
"""

import argparse
import statistics
import time
import tracemalloc

import numpy as np

import terrawatt as tw


def times(f, repeat):
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        out.append(time.perf_counter() - t)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("grid")
    ap.add_argument("--repeat", type=int, default=30)
    a = ap.parse_args()
    costs = np.load(a.grid)
    n = costs.shape[0]
    goal = (costs.shape[1] - 1, n - 1)
    tw.plan(costs, (0, 0), goal)  # warm
    t = times(lambda: tw.plan(costs, (0, 0), goal), a.repeat)
    print(f"terrawatt.plan on {costs.shape} float64: median {statistics.median(t) * 1e3:.1f} ms, best {min(t) * 1e3:.1f} ms ({a.repeat} runs)")
    small = np.full((3, 3), 10.0)
    t = times(lambda: tw.plan(small, (0, 0), (2, 2)), 2000)
    print(f"per-call constant (3×3 grid): median {statistics.median(t) * 1e6:.1f} µs")
    for name, arr in [("float64 C", costs), ("float64 Fortran", np.asfortranarray(costs)), ("float32", costs.astype(np.float32))]:
        tracemalloc.start()
        tw.plan(arr, (0, 0), goal)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        print(f"numpy-side allocation during plan, {name}: {peak / 1e6:.1f} MB (the input is {arr.nbytes / 1e6:.0f} MB)")


if __name__ == "__main__":
    main()
