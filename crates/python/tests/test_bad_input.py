"""Bad input from Python: each case raises the documented exception with a message that names
what is wrong; nothing crashes the interpreter, nothing changes a GP."""

import threading
import time

import numpy as np
import pytest

import terrawatt as tw

COSTS = np.full((6, 8), 10.0)
CONFIG = {"kernel": "PerClass", "noise_std": 1.0, "default": {"mean": 40.0, "signal_std": 5.0, "length_scale_m": 3.0}}


@pytest.mark.parametrize(
    "call, exc, says",
    [
        (lambda: tw.plan(np.zeros(5), (0, 0), (1, 0)), ValueError, "2-D array"),
        (lambda: tw.plan(np.zeros((2, 2, 2)), (0, 0), (1, 0)), ValueError, "2-D array"),
        (lambda: tw.plan(np.zeros((0, 3)), (0, 0), (1, 0)), ValueError, "empty"),
        (lambda: tw.plan(np.array([["a", "b"]]), (0, 0), (1, 0)), TypeError, "real numbers"),
        (lambda: tw.plan(np.full((2, 2), 1 + 1j), (0, 0), (1, 0)), TypeError, "real numbers"),
        (lambda: tw.plan(np.where(np.eye(6, 8) > 0, np.nan, COSTS), (0, 1), (7, 0)), ValueError, "NaN"),
        (lambda: tw.plan(np.where(np.eye(6, 8) > 0, -1.0, COSTS), (0, 1), (7, 0)), ValueError, "-1"),
        (lambda: tw.plan(COSTS, (8, 0), (1, 0)), ValueError, r"start = \(8, 0\) is outside the 8 × 6 map"),
        (lambda: tw.plan(COSTS, (0, 0), (-1, 0)), ValueError, "goal = \\(-1, 0\\) is outside"),
        (lambda: tw.plan(COSTS, (0, 0), (1, 2**70)), ValueError, "outside"),
        (lambda: tw.plan(COSTS, (0, 0.5), (1, 0)), TypeError, "whole numbers"),
        (lambda: tw.plan(COSTS, (0,), (1, 0)), TypeError, "cell"),
        (lambda: tw.plan(COSTS, (0, 0), (1, 0), algorithm="bfs"), ValueError, "dijkstra"),
        (lambda: tw.plan(COSTS, (0, 0), (1, 0), cell_size_m=0.0), ValueError, "cell_size_m"),
        (lambda: tw.plan(COSTS, (0, 0), (1, 0), cell_size_m=float("nan")), ValueError, "cell_size_m"),
        (lambda: tw.plan(COSTS, (0, 0), (1, 0), elevation_m=np.zeros((6, 8))), ValueError, "mass_kg"),
        (lambda: tw.plan(COSTS, (0, 0), (1, 0), elevation_m=np.zeros((5, 8)), mass_kg=1.0), ValueError, "shape"),
        (lambda: tw.plan(COSTS, (0, 0), (1, 0), elevation_m=np.zeros((6, 8)), mass_kg=-1.0), ValueError, "mass_kg"),
        (lambda: tw.cost_to_go(COSTS, (9, 9)), ValueError, "goal"),
        (lambda: tw.EnergyGP(np.zeros((3, 3)), CONFIG), TypeError, "integer array"),
        (lambda: tw.EnergyGP(np.full((3, 3), -1), CONFIG), ValueError, r"classes\[0, 0\] = -1 is not a class id"),
        (lambda: tw.EnergyGP(np.full((3, 3), 70000), CONFIG), ValueError, "not a class id"),
        (lambda: tw.EnergyGP(np.zeros(3, dtype=int), CONFIG), ValueError, "2-D"),
        (lambda: tw.EnergyGP(np.zeros((3, 3), dtype=int), dict(CONFIG, nosie_std=1.0)), ValueError, "unknown field `nosie_std`"),
        (lambda: tw.EnergyGP(np.zeros((3, 3), dtype=int), dict(CONFIG, noise_std=-1.0)), ValueError, "noise"),
        (lambda: tw.EnergyGP(np.zeros((3, 3), dtype=int), dict(CONFIG, default={"mean": 40.0, "signal_std": -5.0, "length_scale_m": 3.0})), ValueError, "signal_std"),
        (lambda: tw.EnergyGP(np.zeros((3, 3), dtype=int), dict(CONFIG, kernel="Both")), ValueError, "kernel|variant"),
        (lambda: tw.EnergyGP(np.zeros((3, 3), dtype=int), {"kernel": "PerClass"}), ValueError, "missing field"),
        (lambda: tw.EnergyGP(np.zeros((3, 3), dtype=int), 42), TypeError, "config"),
        (lambda: tw.EnergyGP(np.zeros((3, 3), dtype=int), "/nonexistent/gp.ron"), FileNotFoundError, "gp.ron"),
        (lambda: tw.read_class_map("/nonexistent/classes.png"), FileNotFoundError, "classes.png"),
        (lambda: tw.read_elevation("/nonexistent/dem.tif"), FileNotFoundError, "dem.tif"),
    ],
)
def test_bad_input_raises(call, exc, says):
    with pytest.raises(exc, match=says):
        call()


def test_unreachable_and_impassable_endpoints():
    c = COSTS.copy()
    c[:, 4] = np.inf
    with pytest.raises(ValueError, match="(?i)reach"):
        tw.plan(c, (0, 0), (7, 0))
    assert np.isinf(tw.cost_to_go(c, (7, 0))[0, 0])
    with pytest.raises(ValueError, match="(?i)impassable"):
        tw.plan(c, (4, 0), (7, 0))


def test_a_bad_batch_changes_nothing():
    gp = tw.EnergyGP(np.zeros((5, 5), dtype=np.int16), CONFIG)
    gp.add([0, 1], [0, 1], [41.0, 43.0])
    before = gp.predict(return_std=True)
    lml = gp.log_marginal_likelihood()
    for x, y, e, exc, says in [
        ([0, 9], [0, 0], [1.0, 2.0], ValueError, r"\(x\[1\], y\[1\]\) = \(9, 0\) is outside"),
        ([0, 1], [0, 0], [1.0, np.inf], ValueError, r"energy\[1\] = inf"),
        ([0, 1], [0], [1.0, 2.0], ValueError, "one length"),
        ([0.5], [0], [1.0], ValueError, "whole"),
        ([[0]], [[0]], [[1.0]], ValueError, "1-D"),
        (["a"], [0], [1.0], TypeError, "integer"),
    ]:
        with pytest.raises(exc, match=says):
            gp.add(x, y, e)
    assert gp.n_measurements == 2
    after = gp.predict(return_std=True)
    np.testing.assert_array_equal(before[0], after[0])
    np.testing.assert_array_equal(before[1], after[1])
    assert gp.log_marginal_likelihood() == lml


def test_the_gil_is_released_during_a_long_plan():
    costs = np.random.default_rng(0).uniform(1.0, 50.0, size=(1200, 1200))
    ticks = []
    done = threading.Event()

    def ticker():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=ticker)
    t.start()
    t0 = time.perf_counter()
    tw.cost_to_go(costs, (1199, 1199))
    t1 = time.perf_counter()
    done.set()
    t.join()
    inside = [x for x in ticks if t0 < x < t1]
    # With the GIL held the ticker could not run at all during the call.
    assert len(inside) >= 3, (t1 - t0, len(inside))


def test_the_limits_of_the_command_line_hold(tmp_path):
    gp = tw.EnergyGP(np.zeros((4, 4), dtype=np.uint8), CONFIG, max_measurements_per_class=3)
    gp.add([0, 1], [0, 0], [40.0, 41.0])
    with pytest.raises(ValueError, match="class 0 would hold more than max_measurements_per_class = 3"):
        gp.add([2, 3], [0, 0], [40.0, 41.0])
    assert gp.n_measurements == 2
    gp.add([2], [0], [40.0])
    np.save(tmp_path / "big.npy", np.zeros((20, 30)))
    old = tw.max_cells()
    try:
        tw.set_max_cells(500)
        with pytest.raises(ValueError, match="big.npy"):
            tw.read_energy(tmp_path / "big.npy")
    finally:
        tw.set_max_cells(old)
    assert tw.read_energy(tmp_path / "big.npy").shape == (20, 30)


def test_the_per_gp_limit_is_the_exact_gps():
    cfg = dict(CONFIG, approximation={"ReducedRank": {}})
    gp = tw.EnergyGP(np.zeros((4, 4), dtype=np.uint8), cfg, max_measurements_per_class=3)
    gp.add([0, 1, 2, 3], [0, 0, 0, 0], [40.0, 41.0, 42.0, 43.0])
    assert gp.n_measurements == 4
