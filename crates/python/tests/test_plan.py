"""plan and cost_to_go against scipy.sparse.csgraph.dijkstra on the same 8-connected graph,
built here from method.md §2 (no corner cutting; a move's energy is its length times the mean
of the two cells' costs; with an elevation, the 3-D length and the work m·g·Δh, at least 0), and against `terrawatt plan`."""

import math

import numpy as np
import pytest
import scipy.sparse
import scipy.sparse.csgraph

import terrawatt as tw
from conftest import cli_json

G = 9.80665  # standard gravity, m/s², as the Rust crates use it


def graph(costs, s, heights=None, mass=None):
    """The grid graph as a scipy sparse matrix: node y*w + x."""
    h, w = costs.shape
    rows, cols, vals = [], [], []
    for y in range(h):
        for x in range(w):
            if not np.isfinite(costs[y, x]):
                continue
            for dx in (-1, 0, 1):
                for dy in (-1, 0, 1):
                    if dx == dy == 0:
                        continue
                    nx, ny = x + dx, y + dy
                    if not (0 <= nx < w and 0 <= ny < h) or not np.isfinite(costs[ny, nx]):
                        continue
                    if dx and dy and not (np.isfinite(costs[y, nx]) and np.isfinite(costs[ny, x])):
                        continue  # no corner cutting
                    d = s * (math.sqrt(2.0) if dx and dy else 1.0)
                    if heights is None:
                        e = 0.5 * d * (costs[y, x] + costs[ny, nx])
                    else:
                        # E = max(0, (e_a + e_b)/2 · ℓ + m·g·Δh), ℓ = √(d² + Δh²)
                        dh = heights[ny, nx] - heights[y, x]
                        e = max(0.0, 0.5 * math.hypot(d, dh) * (costs[y, x] + costs[ny, nx]) + mass * G * dh)
                    rows.append(y * w + x)
                    cols.append(ny * w + nx)
                    vals.append(e if e > 0 else 1e-300)  # scipy drops explicit zeros
    return scipy.sparse.csr_matrix((vals, (rows, cols)), shape=(h * w, h * w))


def random_grid(rng, h, w, walls=0.2):
    c = rng.uniform(5.0, 80.0, size=(h, w))
    c[rng.random((h, w)) < walls] = np.inf
    c[0, 0] = c[-1, -1] = 30.0
    return c


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("algorithm", ["dijkstra", "astar"])
def test_plan_and_cost_to_go_match_scipy(seed, algorithm):
    rng = np.random.default_rng(seed)
    h, w = int(rng.integers(3, 14)), int(rng.integers(3, 14))
    s = [0.5, 1.0, 2.5][seed % 3]
    costs = random_grid(rng, h, w)
    goal = (w - 1, h - 1)
    dist = scipy.sparse.csgraph.dijkstra(graph(costs, s).T, indices=(h - 1) * w + (w - 1))
    field = tw.cost_to_go(costs, goal, cell_size_m=s)
    assert field.shape == costs.shape
    np.testing.assert_allclose(field.ravel(), dist, rtol=1e-12)
    if np.isfinite(dist[0]):
        p = tw.plan(costs, (0, 0), goal, cell_size_m=s, algorithm=algorithm)
        assert p.cost_j == pytest.approx(dist[0], rel=1e-12)
        assert p.cells.dtype == np.int64 and p.cells.shape[1] == 2
        assert tuple(p.cells[0]) == (0, 0) and tuple(p.cells[-1]) == goal
        # The path's own energy, summed along its cells, is its cost.
        e = sum(
            0.5 * s * math.hypot(*(b - a)) * (costs[a[1], a[0]] + costs[b[1], b[0]])
            for a, b in zip(p.cells[:-1], p.cells[1:])
        )
        assert e == pytest.approx(p.cost_j, rel=1e-12)
    else:
        with pytest.raises(ValueError, match="(?i)reach"):
            tw.plan(costs, (0, 0), goal, cell_size_m=s, algorithm=algorithm)


@pytest.mark.parametrize("seed", range(4))
def test_gravity_graph_matches_scipy(seed):
    rng = np.random.default_rng(100 + seed)
    h, w = 9, 11
    costs = random_grid(rng, h, w, walls=0.1)
    heights = rng.uniform(0.0, 3.0, size=(h, w))
    mass = 25.0
    dist = scipy.sparse.csgraph.dijkstra(graph(costs, 1.0, heights, mass).T, indices=(h - 1) * w + (w - 1))
    field = tw.cost_to_go(costs, (w - 1, h - 1), elevation_m=heights, mass_kg=mass)
    np.testing.assert_allclose(field.ravel(), dist, rtol=1e-9, atol=1e-9)
    for algorithm in ("dijkstra", "astar"):
        if np.isfinite(dist[0]):
            p = tw.plan(costs, (0, 0), (w - 1, h - 1), elevation_m=heights, mass_kg=mass, algorithm=algorithm)
            assert p.cost_j == pytest.approx(dist[0], rel=1e-9, abs=1e-9)


def test_nodata_heights_are_impassable():
    costs = np.full((5, 5), 10.0)
    heights = np.zeros((5, 5))
    heights[1:, 2] = np.nan  # a nodata wall with a gap in row 0
    p = tw.plan(costs, (0, 4), (4, 4), elevation_m=heights, mass_kg=10.0)
    assert all(not (x == 2 and y >= 1) for x, y in p.cells)
    field = tw.cost_to_go(costs, (4, 4), elevation_m=heights, mass_kg=10.0)
    assert np.isinf(field[2, 2])


def test_every_layout_and_dtype_gives_the_same_plan():
    rng = np.random.default_rng(7)
    costs = random_grid(rng, 12, 17, walls=0.1)
    costs[np.isinf(costs)] = 1000.0
    want = tw.plan(costs, (0, 0), (16, 11))
    for variant in (
        np.asfortranarray(costs),
        np.ascontiguousarray(np.pad(costs, 1)[1:-1, 1:-1]),
        np.pad(costs, ((0, 0), (0, 3)))[:, :17],  # strided rows
        costs.T.copy().T,
        costs.tolist(),
    ):
        got = tw.plan(variant, (0, 0), (16, 11))
        assert got.cost_j == want.cost_j
        np.testing.assert_array_equal(got.cells, want.cells)
    ints = np.round(costs).astype(np.int32)
    assert tw.plan(ints, (0, 0), (16, 11)).cost_j == tw.plan(ints.astype(np.float64), (0, 0), (16, 11)).cost_j
    f32 = costs.astype(np.float32)
    assert tw.plan(f32, (0, 0), (16, 11)).cost_j == tw.plan(f32.astype(np.float64), (0, 0), (16, 11)).cost_j
    # numpy integers and whole floats are cells too.
    assert tw.plan(costs, (np.int64(0), 0.0), np.array([16, 11])).cost_j == want.cost_j


def test_equal_to_the_cli(root, tmp_path):
    grid = root / "fixtures/plan/energy.csv"
    costs = tw.read_energy(grid)
    got = tw.plan(costs, (0, 14), (19, 0))
    cli = cli_json("plan", "--energy", grid, "--from", "0,14", "--to", "19,0")
    assert got.cost_j == cli["cost_j"] and got.length_m == cli["length_m"]
    assert got.cells.tolist() == cli["cells"]
    heights = tw.read_elevation(root / "fixtures/plan/elevation.csv")
    got = tw.plan(costs, (0, 14), (19, 0), elevation_m=heights, mass_kg=40.0, cell_size_m=2.0)
    cli = cli_json(
        "plan", "--energy", grid, "--from", "0,14", "--to", "19,0",
        "--elevation", root / "fixtures/plan/elevation.csv", "--mass-kg", "40", "--cell-size", "2",
    )
    assert (got.cost_j, got.length_m) == (cli["cost_j"], cli["length_m"])
