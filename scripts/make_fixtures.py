#!/usr/bin/env python3
"""Writes the four table scenarios' grids into fixtures/scenarios/ (dev script; the outputs are
committed, so nothing here runs in CI). Each scenario: a 120 x 120 map of 1 m cells with three
terrain classes, ground truth = per-class level x (1 + smooth variation of about +-5%),
seeded. See docs/reproducing.md for what each scenario is meant to show.

    python3 scripts/make_fixtures.py
"""
import os

import numpy as np

N = 120
OUT = os.path.join(os.path.dirname(__file__), "..", "fixtures", "scenarios")


def smooth_field(rng, sigma_cells=6.0):
    """Zero-mean, unit-std smooth random field (white noise blurred by a Gaussian)."""
    white = rng.standard_normal((N, N))
    k = np.arange(-3 * int(sigma_cells), 3 * int(sigma_cells) + 1)
    g = np.exp(-(k**2) / (2 * sigma_cells**2))
    g /= g.sum()
    f = np.apply_along_axis(lambda r: np.convolve(r, g, mode="same"), 1, white)
    f = np.apply_along_axis(lambda c: np.convolve(c, g, mode="same"), 0, f)
    return (f - f.mean()) / f.std()


def write(name, classes, levels, seed):
    rng = np.random.default_rng(seed)
    truth = np.zeros((N, N))
    for c, level in levels.items():
        truth[classes == c] = level
    truth *= 1.0 + 0.05 * smooth_field(rng)
    d = os.path.join(OUT, name)
    os.makedirs(d, exist_ok=True)
    np.savetxt(os.path.join(d, "classes.csv"), classes, delimiter=",", fmt="%d")
    np.savetxt(os.path.join(d, "energy.csv"), truth, delimiter=",", fmt="%.6f")


yy, xx = np.mgrid[0:N, 0:N]
# Start (6, 113) bottom-left, goal (113, 6) top-right in every scenario; one contiguous region
# per class, so that measurements inform a class's whole region (length scale 40 m).

# 1. Costly middle: rough (2) covers the straight line, a dirt road (0) runs along the left and
#    top edges, grass (1) fills the bottom-right. The robot starts at the rough region's edge:
#    it explores the costly area, then finds the road and follows it like the optimum.
c = np.full((N, N), 2)
c[(xx + yy > 150) | (yy > 108) | (xx > 108)] = 1
c[:, 0:6] = 0
c[0:6, :] = 0
write("1-costly-middle", c, {0: 35.0, 1: 60.0, 2: 80.0}, 1)

# 2. Cheap band: grass (1) on the straight line, a rough patch (2) across it in the middle, and a
#    dirt band (0) parallel to the straight line, 15 cells off it: explore, then ride the band.
c = np.ones((N, N), int)
c[(xx - 55) ** 2 + (yy - 55) ** 2 < 14**2] = 2
c[np.abs(xx + yy - 140) < 5] = 0
write("2-cheap-band", c, {0: 35.0, 1: 60.0, 2: 110.0}, 2)

# 3. Leave a class unexplored: grass (1) on the straight line, a dirt road (0) a little off it
#    (up x = 21, then along y = 21), and a cheap sand patch (2) far off in the bottom-right
#    corner that is not worth the detour once the road is known.
c = np.ones((N, N), int)
c[(np.abs(xx - 21) < 4) & (yy >= 17) & (yy < 118)] = 0
c[(np.abs(yy - 21) < 4) & (xx >= 17) & (xx < 118)] = 0
c[(xx > 96) & (yy > 96)] = 2
write("3-unexplored-class", c, {0: 35.0, 1: 65.0, 2: 38.0}, 3)

# 4. Explore two classes, then go: grass (1) start area, gravel (2) on the straight line beyond
#    it, and a dirt region (0) in the top-left: the robot measures grass, then gravel, then
#    tries the dirt and takes it to the goal.
c = np.ones((N, N), int)
c[(xx + yy < 177) & (xx + yy > 105)] = 2
c[(xx < 60) & (yy < 60)] = 0
c[(yy < 18)] = 0
write("4-two-classes", c, {0: 40.0, 1: 70.0, 2: 95.0}, 4)


# The initialisation figure (fixtures/init/): 100 x 50, grass (1) everywhere but a dirt road (0)
# 12 rows above the straight line from start to goal; only the admissible initial cost explores it.
N_INIT_W, N_INIT_H = 100, 50
c = np.ones((N_INIT_H, N_INIT_W), int)
c[28:33, :] = 0
truth = np.where(c == 0, 30.0, 75.0)
d = os.path.join(OUT, "..", "init")
os.makedirs(d, exist_ok=True)
np.savetxt(os.path.join(d, "classes.csv"), c, delimiter=",", fmt="%d")
np.savetxt(os.path.join(d, "energy.csv"), truth, delimiter=",", fmt="%.6f")


# The slope scenario (fixtures/slope/): 120 x 80 cells of 1 m, grass (1) with a straight dirt
# road (0) from start to goal over a 6 m hill (Gaussian, sigma 14 m: grades up to 26%), and a
# bypass road around the hill's north side (diagonal up, along y = 10, diagonal down). Ground truth from the physics of
# a 60 kg robot with eta = 0.7: dirt mu 0.04 (33.6 J/m), grass mu 0.09 (75.7 J/m). Flat, the
# straight road is best; with the gravity term (descents steeper than mu/eta give nothing back)
# the bypass is.
SW, SH = 120, 80
syy, sxx = np.mgrid[0:SH, 0:SW] + 0.5
elevation = 6.0 * np.exp(-((sxx - 60) ** 2 + (syy - 40) ** 2) / (2 * 14.0**2))
c = np.ones((SH, SW), int)
c[(syy >= 38) & (syy < 42)] = 0
# The bypass: diagonal from (20, 40) up to y = 12, along y = 10, diagonal back down to (100, 40).
up = (np.abs((sxx - 20) + (syy - 40)) < 2.2) & (sxx >= 18) & (sxx <= 52)
down = (np.abs((sxx - 100) - (syy - 40)) < 2.2) & (sxx >= 68) & (sxx <= 102)
along = (syy >= 8) & (syy < 12) & (sxx >= 46) & (sxx < 74)
c[(up | down | along) & (syy <= 42)] = 0
g = 9.80665
truth = np.where(c == 0, 60 * g * 0.04 / 0.7, 60 * g * 0.09 / 0.7)
d = os.path.join(OUT, "..", "slope")
os.makedirs(d, exist_ok=True)
np.savetxt(os.path.join(d, "classes.csv"), c, delimiter=",", fmt="%d")
np.savetxt(os.path.join(d, "energy.csv"), truth, delimiter=",", fmt="%.6f")
np.savetxt(os.path.join(d, "elevation.csv"), elevation, delimiter=",", fmt="%.6f")
