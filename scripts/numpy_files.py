"""numpy's side of crates/cli/tests/numpy_files.rs: writes the arrays terrawatt reads, then
reads back with numpy what terrawatt wrote and checks it bit for bit.

    python3 scripts/numpy_files.py write DIR
    python3 scripts/numpy_files.py check DIR   # after the terrawatt commands of the test
"""
import sys

import numpy as np

H, W = 7, 9


def write(d):
    rng = np.random.default_rng(7)
    classes = rng.integers(0, 3, size=(H, W)).astype(np.uint8)
    classes[0, :] = 0  # a passable way from (0, 0) to (8, 6) for the plans on the estimate
    classes[:, W - 1] = 1
    # Fortran order on purpose: terrawatt must read the logical [row, column] order.
    np.save(f"{d}/classes.npy", np.asfortranarray(classes))
    np.savetxt(f"{d}/classes.csv", classes, fmt="%d", delimiter=",")
    np.savez_compressed(f"{d}/scene.npz", classes=classes.astype(np.int64))
    energy = rng.uniform(5.0, 50.0, size=(H, W)).astype(np.float32)
    energy[3, 2:7] = np.inf
    np.save(f"{d}/energy.npy", energy.astype(">f4"))  # big-endian float32
    np.savetxt(f"{d}/energy.csv", energy.astype(np.float64), fmt="%.17g", delimiter=",")
    with open(f"{d}/m.csv", "w") as f:
        f.write("x,y,energy\n0,0,31.5\n1,0,33.0\n4,5,12.25\n8,6,44.0\n")


def check(d):
    rows = np.loadtxt(f"{d}/est.csv", delimiter=",", skiprows=1)
    assert rows.shape == (H * W, 5), rows.shape
    classes = rows[:, 2].reshape(H, W).astype(np.uint16)
    mean = rows[:, 3].reshape(H, W)
    var = rows[:, 4].reshape(H, W)
    masked = np.where(classes == 2, np.inf, mean)  # the test passes --impassable 2

    def same_bits(a, b, what):
        assert a.dtype == b.dtype and a.shape == b.shape, (what, a.dtype, a.shape, b.dtype, b.shape)
        assert np.array_equal(a.view(np.uint8), b.view(np.uint8)), what

    m = np.load(f"{d}/mean.npy")
    assert m.flags["C_CONTIGUOUS"]
    same_bits(m, masked, "mean.npy")
    z = np.load(f"{d}/est.npz")
    assert z.files == ["classes", "energy_j_per_m", "std_j_per_m"], z.files
    same_bits(z["classes"], classes, "est.npz classes")
    same_bits(z["energy_j_per_m"], masked, "est.npz energy_j_per_m")
    same_bits(z["std_j_per_m"], np.sqrt(np.maximum(var, 0.0)), "est.npz std_j_per_m")
    same_bits(np.loadtxt(f"{d}/mean.csv", delimiter=","), masked, "mean.csv (the CSV grid writer)")
    print("numpy read back every array bit for bit")


if __name__ == "__main__":
    {"write": write, "check": check}[sys.argv[1]](sys.argv[2])
