#!/usr/bin/env python3
"""How the field test's start/goal pairs were chosen (dev script; nothing here runs in CI).

On the farm of fixtures/field/ (classes.csv, written by `cargo xtask field-layout`) with the
ground truth of field.ron's robot (dirt 0.11, grass 0.15 rolling resistance, 25 kg, eta 0.6:
44.9 and 61.3 J/m; corn impassable), it lists start/goal pairs on a 3 m lattice whose shortest
path is near the paper's lengths (55 m and 27 m) and whose ground-truth optimum is 3-10% longer
and 10-25% cheaper than the shortest path, the paper's situation. The pairs in field.ron were
picked from this list; what the online method then does is measured by reproduce-table.

    python3 scripts/field_pairs.py
"""
import os

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

HERE = os.path.dirname(__file__)
S = 0.5
G = 9.80665
COST = {0: 25 * G * 0.11 / 0.6, 1: 25 * G * 0.15 / 0.6}  # J/m; class 2 (corn) impassable

classes = np.loadtxt(os.path.join(HERE, "..", "fixtures", "field", "classes.csv"), delimiter=",").astype(int)
H, W = classes.shape
e = np.full((H, W), np.inf)
for c, v in COST.items():
    e[classes == c] = v


def graph(cost):
    ok = np.isfinite(cost)
    idx = -np.ones((H, W), int)
    idx[ok] = np.arange(ok.sum())
    rows, cols, w = [], [], []
    for dy, dx in [(0, 1), (1, 0), (1, 1), (1, -1), (0, -1), (-1, 0), (-1, -1), (-1, 1)]:
        for y in range(H):
            for x in range(W):
                y2, x2 = y + dy, x + dx
                if not (0 <= y2 < H and 0 <= x2 < W) or not (ok[y, x] and ok[y2, x2]):
                    continue
                if dx and dy and not (ok[y, x2] and ok[y2, x]):
                    continue  # no corner cutting
                d = S * (2**0.5 if dx and dy else 1)
                rows.append(idx[y, x])
                cols.append(idx[y2, x2])
                w.append((cost[y, x] + cost[y2, x2]) / 2 * d)
    n = ok.sum()
    return coo_matrix((w, (rows, cols)), shape=(n, n)).tocsr(), idx


Ge, idx = graph(e)
Gu, _ = graph(np.where(np.isfinite(e), 1.0, np.inf))
cell_of = {idx[y, x]: (x, y) for y in range(H) for x in range(W) if idx[y, x] >= 0}


def walk(pred, s, g):
    p = [g]
    while p[-1] != s:
        p.append(pred[p[-1]])
    return p[::-1]


def length_energy(p):
    L = E = 0.0
    for a, b in zip(p, p[1:]):
        (x1, y1), (x2, y2) = cell_of[a], cell_of[b]
        d = S * (2**0.5 if x1 != x2 and y1 != y2 else 1)
        L += d
        E += (e[y1, x1] + e[y2, x2]) / 2 * d
    return L, E


CHOSEN = {((20, 20), (86, 68)), ((20, 62), (74, 62))}  # field.ron's "path 1" and "path 2"
lattice = [(x, y) for y in range(2, H, 6) for x in range(2, W, 6) if np.isfinite(e[y, x])]
for target in (55, 27):
    print(f"shortest path near {target} m:")
    found = []
    for s in lattice:
        si = idx[s[1], s[0]]
        _, pe = dijkstra(Ge, indices=si, return_predecessors=True)
        du, pu = dijkstra(Gu, indices=si, return_predecessors=True)
        for g in lattice:
            gi = idx[g[1], g[0]]
            if gi <= si or abs(du[gi] - target) >= 3:
                continue
            ls, es = length_energy(walk(pu, si, gi))
            lo, eo = length_energy(walk(pe, si, gi))
            if 1.03 < lo / ls < 1.10 and 0.10 < 1 - eo / es < 0.25:
                found.append((1 - eo / es, s, g, ls, es, lo, eo))
    found.sort(reverse=True)
    print(f"  {len(found)} pairs; the best 10 by saving, then the pair field.ron uses:")
    for rank, (saved, s, g, ls, es, lo, eo) in enumerate(found, 1):
        if rank <= 10 or (s, g) in CHOSEN:
            print(f"  #{rank} {s} -> {g}: shortest {ls:.1f} m {es:.0f} J, optimum {lo:.1f} m {eo:.0f} J, saves {100 * saved:.1f}%")
