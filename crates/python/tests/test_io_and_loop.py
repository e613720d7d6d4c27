"""Readers, measure, Scenario.run and study, each equal to the command line's output for the
same inputs."""

import csv
import json

import numpy as np
import pytest

import terrawatt as tw
from conftest import cli_json, run_cli


def read_measurements(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return (
        np.array([int(r["x"]) for r in rows]),
        np.array([int(r["y"]) for r in rows]),
        np.array([float(r["energy"]) for r in rows]),
    )


def test_readers(root, tmp_path):
    f = root / "fixtures/field"
    classes = tw.read_class_map(f / "segmentation.png", f / "palette.csv")
    assert classes.dtype == np.uint16 and classes.ndim == 2
    np.testing.assert_array_equal(classes, tw.read_class_map(f / "classes.csv"))
    h = tw.read_elevation(f / "elevation.csv")
    assert h.dtype == np.float64 and h.shape == classes.shape
    e = tw.read_energy(root / "fixtures/plan/energy.csv")
    assert np.isinf(e).any() and e.dtype == np.float64
    np.save(tmp_path / "e.npy", e)
    np.testing.assert_array_equal(tw.read_energy(tmp_path / "e.npy"), e)
    with pytest.raises(FileNotFoundError, match="nope.csv"):
        tw.read_energy(tmp_path / "nope.csv")
    (tmp_path / "bad.csv").write_text("1,2\n3\n")
    with pytest.raises(ValueError, match="bad.csv"):
        tw.read_energy(tmp_path / "bad.csv")


@pytest.mark.parametrize("form", ["path", "array", "fortran", "columns"])
def test_measure_equals_terrawatt_measure(root, tmp_path, form):
    f = root / "fixtures/field"
    out = tmp_path / "m.csv"
    run_cli("measure", "--telemetry", f / "robot-log.csv", "--classes", f / "segmentation.png", "--palette", f / "palette.csv",
            "--elevation", f / "elevation.csv", "--mass-kg", "25", "--drivetrain-efficiency", "0.6", "--cell-size", "0.5",
            "--out", out)
    x, y, e = read_measurements(out)
    classes = tw.read_class_map(f / "segmentation.png", f / "palette.csv")
    log = np.genfromtxt(f / "robot-log.csv", delimiter=",", names=True)
    telemetry = {
        "path": f / "robot-log.csv",
        "array": np.column_stack([log[c] for c in ("t_s", "x_m", "y_m", "voltage_v", "current_a")]),
        "fortran": np.asfortranarray(np.column_stack([log[c] for c in ("t_s", "x_m", "y_m", "voltage_v", "current_a")])),
        "columns": {c: log[c] for c in log.dtype.names},
    }[form]
    m = tw.measure(telemetry, classes, cell_size_m=0.5, elevation_m=tw.read_elevation(f / "elevation.csv"), mass_kg=25,
                   drivetrain_efficiency=0.6)
    np.testing.assert_array_equal(m["x"], x)
    np.testing.assert_array_equal(m["y"], y)
    np.testing.assert_array_equal(m["energy_j_per_m"], e)
    assert m["distance_m"].shape == e.shape and m["idle_energy_j"] >= 0.0


def test_bad_telemetry_names_the_sample():
    classes = np.zeros((4, 4), dtype=np.int32)
    rows = np.array([[0.0, 0.5, 0.5, 24.0, 1.0], [0.1, 0.6, 0.5, 24.0, 1.0], [0.1, 0.7, 0.5, 24.0, 1.0]])
    with pytest.raises(ValueError, match="sample 2: t_s = 0.1 does not increase"):
        tw.measure(rows, classes)
    rows[2, 0], rows[1, 3] = 0.2, np.nan
    with pytest.raises(ValueError, match="sample 1: voltage_v = NaN"):
        tw.measure(rows, classes)
    with pytest.raises(ValueError, match=r"\(n, 5\)"):
        tw.measure(rows[:, :4], classes)
    with pytest.raises(ValueError, match="missing the columns current_a"):
        tw.measure({"t_s": [0], "x_m": [0], "y_m": [0], "voltage_v": [0]}, classes)
    empty = tw.measure(np.zeros((0, 5)), classes)
    assert empty["x"].shape == (0,) and empty["energy_j_per_m"].shape == (0,)


def test_scenario_run_equals_terrawatt_simulate(root):
    path = root / "fixtures/scenarios/3-unexplored-class.ron"
    s = tw.Scenario.load(path)
    episodes = s.run()
    cli = cli_json("simulate", "--scenario", path, "--method", "all")
    assert [e.method for e in episodes] == [c["method"] for c in cli] == ["ours", "shortest", "local", "optimal"]
    for e, c in zip(episodes, cli):
        assert (e.energy_j, e.length_m, e.replans, e.measured_cells) == (c["energy_j"], c["length_m"], c["replans"], c["measured_cells"])
        assert e.cells.tolist() == c["cells"]
    one = s.run("ours")
    assert len(one) == 1 and one[0].energy_j == episodes[0].energy_j
    with pytest.raises(ValueError, match="method must be one of"):
        s.run("fastest")
    with pytest.raises(FileNotFoundError):
        tw.Scenario.load(root / "fixtures/scenarios/nope.ron")


def test_study_equals_terrawatt_study(tmp_path):
    out = tmp_path / "study"
    run_cli("study", "--preset", "informative", "--seeds", "3..7", "--size", "16", "--out", out)
    with open(out / "episodes.csv") as f:
        rows = list(csv.DictReader(f))
    got = tw.study("informative", seeds=range(3, 7), size=16)
    assert set(got) == set(rows[0])
    assert len(got["seed"]) == len(rows)
    for k in got:
        want = [r[k] for r in rows]
        if got[k].dtype.kind in "iuf":
            np.testing.assert_array_equal(got[k], np.array(want, dtype=got[k].dtype))
        else:
            assert got[k].tolist() == want
    parts = [tw.study("informative", seeds=range(3, 7), shard=(k, 2), size=16) for k in (1, 2)]
    seeds = sorted(set(parts[0]["seed"].tolist()) | set(parts[1]["seed"].tolist()))
    assert seeds == [3, 4, 5, 6] and not set(parts[0]["seed"].tolist()) & set(parts[1]["seed"].tolist())
    pd = pytest.importorskip("pandas")
    df = got.to_pandas()
    assert isinstance(df, pd.DataFrame) and len(df) == len(rows)
    assert "informative" in tw.study_presets()
    with pytest.raises(ValueError, match="no study preset"):
        tw.study("informatve", seeds=range(0, 2))
    with pytest.raises(ValueError, match="empty"):
        tw.study("informative", seeds=range(5, 2))
    with pytest.raises(ValueError, match="1 <= K <= N"):
        tw.study("informative", seeds=range(0, 4), shard=(3, 2))
    with pytest.raises(TypeError):
        tw.study("informative", seeds=range(0, 10, 2))
