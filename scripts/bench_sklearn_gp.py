#!/usr/bin/env python3
"""Side-by-side: scikit-learn's GaussianProcessRegressor vs terrawatt's GP on the same data.

Dev script only (never a dependency of the product). Usage:

    pip install scikit-learn numpy    # dev only
    python3 scripts/bench_sklearn_gp.py [--dir target/bench/gp]

Data (seed 7): 2010 measurements at random cell centres of a 500 m x 500 m map with 1 m cells,
values 50 + U(-8, 8) J/m; kernel sigma_f = 5 J/m, length scale 10 m, noise 1 J/m, prior mean
50 J/m (sklearn: ConstantKernel(25, fixed) * RBF(10, fixed), alpha = 1, optimizer None, on y - 50).

1. Refit: sklearn fits all 2010 points (what it must do when 10 arrive); terrawatt appends the
   last 10 to a GP holding the first 2000.
2. Posterior mean over all 250 000 cell centres with the 2000 measurements: sklearn `predict`
   vs terrawatt's lattice mean; the two means are compared number by number.
3. Peers of terrawatt's own fast paths, in numpy/scipy (OpenBLAS): the same separable lattice
   formula (`mean = mu + (s2 * alpha * Ey) @ Ex.T`, two exp tables and one GEMM), and a bordered
   Cholesky append of 10 onto 2000 with a preallocated factor (scipy `solve_triangular`, a
   10 x 10 `cholesky`, the new rows written in place, then `alpha` by two triangular solves).
Step 2 of terrawatt and the comparison run in `cargo run --release -p xtask -- gp-compare`.
"""
import argparse
import os
import subprocess
import time

import numpy as np
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel

SIDE, N_BASE, N_BATCH = 500, 2000, 10
MEAN, SIGNAL, LENGTH, NOISE = 50.0, 5.0, 10.0, 1.0


def best_of(f, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--dir", default="target/bench/gp")
    args = ap.parse_args()
    os.makedirs(args.dir, exist_ok=True)
    rng = np.random.default_rng(7)
    n = N_BASE + N_BATCH
    cx, cy = rng.integers(0, SIDE, n), rng.integers(0, SIDE, n)
    e = MEAN + rng.uniform(-8.0, 8.0, n)
    with open(os.path.join(args.dir, "measurements.csv"), "w") as f:
        f.write("x,y,energy\n")
        for x, y, v in zip(cx, cy, e):
            f.write(f"{int(x)},{int(y)},{float(v)!r}\n")
    X = np.c_[cx + 0.5, cy + 0.5]

    def model():
        kernel = ConstantKernel(SIGNAL**2, "fixed") * RBF(LENGTH, "fixed")
        return GaussianProcessRegressor(kernel=kernel, alpha=NOISE**2, optimizer=None, normalize_y=False)

    t_fit, _ = best_of(lambda: model().fit(X, e - MEAN), 3)
    print(f"sklearn refit on {n} points: {t_fit * 1e3:.1f} ms (best of 3)")

    gpr = model().fit(X[:N_BASE], e[:N_BASE] - MEAN)
    c = np.arange(SIDE) + 0.5
    Q = np.c_[np.tile(c, SIDE), np.repeat(c, SIDE)]  # row-major: x fastest
    t_pred, mean = best_of(lambda: gpr.predict(Q) + MEAN, 2)
    print(f"sklearn predict (mean) on {len(Q)} cells with {N_BASE} points: {t_pred:.2f} s (best of 2)")
    # 3a. The separable lattice mean in numpy.
    Lf = np.linalg.cholesky(SIGNAL**2 * np.exp(-((X[:N_BASE, None, :] - X[None, :N_BASE, :]) ** 2).sum(-1) / (2 * LENGTH**2)) + NOISE**2 * np.eye(N_BASE))
    from scipy.linalg import cho_solve, cholesky, solve_triangular
    alpha = cho_solve((Lf, True), e[:N_BASE] - MEAN)

    def lattice():
        ey = np.exp(-((c[:, None] - X[None, :N_BASE, 1]) ** 2) / (2 * LENGTH**2)) * (SIGNAL**2 * alpha)
        ex = np.exp(-((c[:, None] - X[None, :N_BASE, 0]) ** 2) / (2 * LENGTH**2))
        return MEAN + ey @ ex.T

    t_lat, lat = best_of(lattice, 7)
    print(f"numpy separable lattice mean, {len(Q)} cells, n = {N_BASE}: {t_lat * 1e3:.1f} ms (best of 7); "
          f"max |numpy - sklearn| = {np.abs(lat.ravel() - mean).max():.2e}")

    # 3b. A bordered Cholesky append with a preallocated factor.
    big = np.zeros((n, n), order="F")
    big[:N_BASE, :N_BASE] = Lf
    w1 = solve_triangular(Lf, e[:N_BASE] - MEAN, lower=True)  # kept between appends, as terrawatt does

    Xn = X[N_BASE:]

    def kernels():
        k_on = SIGNAL**2 * np.exp(-((X[:N_BASE, None, :] - Xn[None, :, :]) ** 2).sum(-1) / (2 * LENGTH**2))
        k_nn = SIGNAL**2 * np.exp(-((Xn[:, None, :] - Xn[None, :, :]) ** 2).sum(-1) / (2 * LENGTH**2)) + NOISE**2 * np.eye(N_BATCH)
        return k_on, k_nn

    def append(given=None):
        L = big
        k_on, k_nn = given if given is not None else kernels()
        z = solve_triangular(L[:N_BASE, :N_BASE], k_on, lower=True, check_finite=False)
        L[N_BASE:, :N_BASE] = z.T
        L[N_BASE:, N_BASE:] = cholesky(k_nn - z.T @ z, lower=True, check_finite=False)
        w2 = solve_triangular(L[N_BASE:, N_BASE:], e[N_BASE:] - MEAN - z.T @ w1, lower=True, check_finite=False)
        return solve_triangular(L, np.r_[w1, w2], lower=True, trans="T", check_finite=False)

    t_app, _ = best_of(append, 20)
    pre = kernels()
    t_app_pre, _ = best_of(lambda: append(pre), 20)
    print(f"scipy bordered append of {N_BATCH} onto {N_BASE}, preallocated factor: {t_app * 1e3:.2f} ms "
          f"(best of 20; {t_app_pre * 1e3:.2f} ms with the kernel values given)")
    np.savetxt(os.path.join(args.dir, "sklearn_mean.csv"), mean.reshape(SIDE, SIDE), delimiter=",", fmt="%.17g")
    with open(os.path.join(args.dir, "sklearn_times.txt"), "w") as f:
        f.write(f"{t_fit} {t_pred}\n")
    subprocess.run(["cargo", "run", "-q", "--release", "-p", "xtask", "--", "gp-compare", "--dir", args.dir], check=True)


if __name__ == "__main__":
    main()
