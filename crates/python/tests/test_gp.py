"""EnergyGP against scikit-learn's GaussianProcessRegressor with a fixed kernel, one regressor
per class (the per-class kernel is block-diagonal), and against `terrawatt estimate`."""

import numpy as np
import pytest
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel

import terrawatt as tw
from conftest import run_cli


def sklearn_posterior(cell_size, xs, ys, values, queries, prior):
    """The posterior of one class's GP by scikit-learn: y − μ ~ GP(0, σ_f² exp(−d²/2ℓ²)) + noise."""
    kernel = ConstantKernel(prior["signal_std"] ** 2, "fixed") * RBF(prior["length_scale_m"], "fixed")
    gpr = GaussianProcessRegressor(kernel=kernel, alpha=prior["noise_std"] ** 2, optimizer=None, normalize_y=False)
    pts = (np.column_stack([xs, ys]) + 0.5) * cell_size
    gpr.fit(pts, np.asarray(values) - prior["mean"])
    mean, std = gpr.predict((queries + 0.5) * cell_size, return_std=True)
    return mean + prior["mean"], std, gpr.log_marginal_likelihood_value_


CASES = [
    # (seed, rows, cols, classes, measurements, cell size)
    (0, 12, 15, 2, 20, 1.0),
    (1, 20, 9, 3, 35, 0.5),
    (2, 7, 7, 1, 6, 2.0),
    (3, 16, 16, 4, 60, 1.0),
    (4, 10, 25, 2, 1, 1.0),
    (5, 14, 11, 3, 40, 0.25),
]


@pytest.mark.parametrize("seed,rows,cols,n_classes,n,s", CASES)
def test_per_class_posterior_matches_sklearn(seed, rows, cols, n_classes, n, s):
    rng = np.random.default_rng(seed)
    classes = rng.integers(0, n_classes, size=(rows, cols)).astype(np.uint8)
    noise = 1.5
    default = {"mean": 40.0, "signal_std": 6.0, "length_scale_m": 3.0 * s}
    overrides = {1: {"mean": 70.0, "signal_std": 10.0, "length_scale_m": 5.0 * s}}
    config = {"kernel": "PerClass", "noise_std": noise, "default": default, "classes": overrides}
    gp = tw.EnergyGP(classes, config, cell_size_m=s)
    x = rng.integers(0, cols, size=n)
    y = rng.integers(0, rows, size=n)
    e = rng.normal(50.0, 8.0, size=n)
    gp.add(x, y, e)
    assert gp.n_measurements == n and gp.shape == (rows, cols)
    mean, std = gp.predict(return_std=True)
    lattice = gp.predict()
    assert mean.shape == std.shape == lattice.shape == (rows, cols)
    np.testing.assert_allclose(lattice, mean, rtol=1e-12, atol=1e-9)
    lml = 0.0
    for c in range(n_classes):
        prior = dict(overrides.get(c, default), noise_std=noise)
        mine = classes[y, x] == c
        qy, qx = np.nonzero(classes == c)
        if not mine.any():
            np.testing.assert_allclose(mean[qy, qx], prior["mean"])
            np.testing.assert_allclose(std[qy, qx], prior["signal_std"])
            continue
        m, sd, l = sklearn_posterior(s, x[mine], y[mine], e[mine], np.column_stack([qx, qy]).astype(float), prior)
        np.testing.assert_allclose(mean[qy, qx], m, atol=1e-6 * prior["signal_std"])
        np.testing.assert_allclose(std[qy, qx], sd, atol=1e-6 * prior["signal_std"])
        lml += l
    assert gp.log_marginal_likelihood() == pytest.approx(lml, rel=1e-9)


def test_distance_only_is_one_gp_over_every_cell():
    rng = np.random.default_rng(9)
    classes = rng.integers(0, 3, size=(9, 13))
    prior = {"mean": 45.0, "signal_std": 7.0, "length_scale_m": 4.0}
    gp = tw.EnergyGP(classes, {"kernel": "DistanceOnly", "noise_std": 2.0, "default": prior})
    x, y, e = rng.integers(0, 13, 25), rng.integers(0, 9, 25), rng.normal(50, 5, 25)
    gp.add(x, y, e)
    qy, qx = np.mgrid[0:9, 0:13]
    m, sd, _ = sklearn_posterior(1.0, x, y, e, np.column_stack([qx.ravel(), qy.ravel()]).astype(float), dict(prior, noise_std=2.0))
    mean, std = gp.predict(return_std=True)
    np.testing.assert_allclose(mean.ravel(), m, atol=1e-5)
    np.testing.assert_allclose(std.ravel(), sd, atol=1e-5)
    assert gp.kernel == "DistanceOnly"


def test_batches_add_up_and_empty_batches_add_nothing():
    rng = np.random.default_rng(3)
    classes = rng.integers(0, 2, size=(10, 10))
    cfg = {"kernel": "PerClass", "noise_std": 1.0, "default": {"mean": 40.0, "signal_std": 5.0, "length_scale_m": 3.0}}
    x, y, e = rng.integers(0, 10, 30), rng.integers(0, 10, 30), rng.normal(45, 4, 30)
    one = tw.EnergyGP(classes, cfg).add(x, y, e)
    parts = tw.EnergyGP(classes, cfg)
    for k in range(0, 30, 7):
        parts.add(x[k:k + 7], y[k:k + 7], e[k:k + 7])
    parts.add([], [], [])
    assert parts.n_measurements == 30
    np.testing.assert_allclose(parts.predict(), one.predict(), rtol=1e-10)


def test_equal_to_terrawatt_estimate(root, tmp_path):
    f = root / "fixtures/field"
    meas = tmp_path / "m.csv"
    run_cli("measure", "--telemetry", f / "robot-log.csv", "--classes", f / "segmentation.png", "--palette", f / "palette.csv",
            "--cell-size", "0.5", "--out", meas)
    est = tmp_path / "est.npz"
    csv = tmp_path / "est.csv"
    path_csv = tmp_path / "path.csv"
    path_csv.write_text("x,y\n20,20\n21,20\n22,21\n23,22\n")
    out = run_cli("estimate", "--classes", f / "segmentation.png", "--palette", f / "palette.csv", "--measurements", meas,
                  "--gp", f / "gp.ron", "--cell-size", "0.5", "--out", csv, "--npz", est, "--path-energy", path_csv)
    import json
    cli_path = json.loads(out.stdout)
    classes = tw.read_class_map(f / "segmentation.png", f / "palette.csv")
    data = np.genfromtxt(meas, delimiter=",", names=True)
    gp = tw.EnergyGP(classes, f / "gp.ron", cell_size_m=0.5)
    gp.add(data["x"].astype(int), data["y"].astype(int), data["energy"])
    mean, std = gp.predict(return_std=True)
    z = np.load(est)
    np.testing.assert_array_equal(z["classes"], classes)
    np.testing.assert_array_equal(z["std_j_per_m"], std)
    rows = np.genfromtxt(csv, delimiter=",", names=True)
    np.testing.assert_array_equal(rows["mean"], mean.ravel())
    m, s = gp.path_energy(np.array([[20, 20], [21, 20], [22, 21], [23, 22]]))
    assert (m, s) == (cli_path["energy_mean_j"], cli_path["energy_std_j"])


@pytest.mark.parametrize("approximation", [{"ReducedRank": {}}, {"ReducedRank": {"basis_per_axis": [30, 24]}}])
def test_the_reduced_rank_gp_agrees_with_the_exact_one(approximation):
    rng = np.random.default_rng(11)
    classes = np.zeros((24, 30), dtype=np.uint8)
    classes[:, 15:] = 1
    base = {"kernel": "PerClass", "noise_std": 1.0, "default": {"mean": 40.0, "signal_std": 6.0, "length_scale_m": 5.0},
            "classes": {1: {"mean": 60.0, "signal_std": 8.0, "length_scale_m": 7.0, "offset_std": 2.0}}}
    exact = tw.EnergyGP(classes, base)
    rr = tw.EnergyGP(classes, dict(base, approximation=approximation))
    x, y, e = rng.integers(0, 30, 80), rng.integers(0, 24, 80), rng.normal(50, 6, 80)
    exact.add(x, y, e)
    rr.add(x, y, e)
    (m1, s1), (m2, s2) = exact.predict(return_std=True), rr.predict(return_std=True)
    np.testing.assert_allclose(m2, m1, atol=1e-4 * 8.0)
    np.testing.assert_allclose(s2, s1, atol=1e-4 * 8.0)
    np.testing.assert_allclose(rr.predict(), m2, rtol=1e-12)
    assert rr.log_marginal_likelihood() == pytest.approx(exact.log_marginal_likelihood(), rel=1e-3)


def test_a_reduced_rank_basis_too_small_for_the_kernel_is_refused():
    cfg = {"kernel": "PerClass", "noise_std": 1.0, "default": {"mean": 40.0, "signal_std": 6.0, "length_scale_m": 0.05},
           "approximation": {"ReducedRank": {}}}
    with pytest.raises(ValueError, match="exact GP"):
        tw.EnergyGP(np.zeros((200, 200), dtype=np.uint8), cfg)
