"""flatbed.run, flatbed.design and the Run they return: the same data as the files the CLI
writes, overrides and designs applied where they say, errors as FlatbedError with the key."""

import csv
import json
import threading
import time

import numpy as np
import pytest

import flatbed

from conftest import QUADROTOR


def test_default_scenario_isolates_the_injected_pitch_fault(quad_run):
    s = quad_run.summary
    assert s["exit"] == {"status": "completed"}
    fault = s["header"]["faults"][0]
    # The label a correct isolation names is the injected fault's.
    assert s["isolated"] == fault["label"]
    assert s["detection_t_s"] >= s["fault_onset_s"]


def test_timeseries_are_one_float64_array_per_column_with_time_first(quad_run):
    ts = quad_run.timeseries
    names = list(ts)
    assert names[0] == "t_s"
    n = len(ts["t_s"])
    header = quad_run.summary["header"]
    # 4 state groups, 3 input groups, 3 columns per residual, 3 masks.
    width = 1 + 4 * len(header["states"]) + 3 * len(header["inputs"])
    width += 3 * len(header["residuals"]) + 3
    assert len(names) == width
    for name, a in ts.items():
        assert isinstance(a, np.ndarray) and a.dtype == np.float64 and a.ndim == 1, name
        assert len(a) == n, name
        assert a.flags["C_CONTIGUOUS"], name
    # One buffer per column, not views into one table.
    assert not np.shares_memory(ts["t_s"], ts[names[1]])
    dt = np.diff(ts["t_s"])
    np.testing.assert_allclose(dt, header["dt_s"], rtol=1e-9)
    assert ts["t_s"][-1] == pytest.approx(quad_run.summary["t_end_s"])


def test_run_with_out_writes_the_cli_files_and_returns_exactly_them(tmp_path, quad_design):
    out = tmp_path / "run"
    r = flatbed.run(QUADROTOR, out=out, design=quad_design, pictures=False)
    for f in ["summary.json", "timeseries.csv", "design.json", "thresholds.json", "run.mcap"]:
        assert (out / f).is_file(), f
    with open(out / "summary.json") as f:
        assert json.load(f) == r.summary
    with open(out / "timeseries.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == list(r.timeseries)
    # Shortest round-trip numbers in the CSV: the arrays equal them bit for bit.
    table = np.array(rows[1:], dtype=np.float64)
    for j, name in enumerate(rows[0]):
        np.testing.assert_array_equal(table[:, j], r.timeseries[name])
    with open(out / "design.json") as f:
        assert json.load(f) == r.design.to_dict()


def test_same_seed_same_bits_and_design_reuse_changes_nothing(quad_run, quad_design):
    again = flatbed.run(QUADROTOR)
    assert again.summary == quad_run.summary
    for name, a in quad_run.timeseries.items():
        np.testing.assert_array_equal(a, again.timeseries[name])
    assert again.design.to_dict() == quad_design.to_dict()


def test_toml_text_runs_as_its_file(quad_run, quad_design):
    text = QUADROTOR.read_text()
    r = flatbed.run(text, design=quad_design)
    assert r.summary["isolated"] == quad_run.summary["isolated"]
    np.testing.assert_array_equal(r.timeseries["meas_theta"], quad_run.timeseries["meas_theta"])


def test_overrides_reach_the_run(quad_design):
    r = flatbed.run(
        QUADROTOR,
        design=quad_design,
        overrides={"faults[0].amplitude": 0.03, "duration_s": 60.0, "seed": 5},
    )
    s = r.summary
    assert s["header"]["faults"][0]["fault"]["amplitude"] == 0.03
    assert s["seed"] == 5
    assert s["t_end_s"] == pytest.approx(60.0)
    # A 0.03 rad bias on θ is still isolated as the θ sensor.
    assert s["isolated"] == s["header"]["faults"][0]["label"]


def test_mass_override_changes_the_hover_thrust():
    text = QUADROTOR.read_text()
    light = flatbed.run(text, overrides={"quadrotor.model.mass_kg": 0.40, "faults": []})
    heavy = flatbed.run(text, overrides={"quadrotor.model.mass_kg": 0.55, "faults": []})
    # Before the manoeuvre (t < 5 s) the vehicle hovers: feedforward thrust = m·g.
    for r, m in [(light, 0.40), (heavy, 0.55)]:
        t = r.timeseries["t_s"]
        ff = r.timeseries["ff_u1"][(t > 1.0) & (t < 4.0)]
        np.testing.assert_allclose(ff, m * 9.81, rtol=1e-9)


def test_unknown_override_key_is_an_error_naming_it():
    with pytest.raises(flatbed.FlatbedError, match="mass_kgg"):
        flatbed.run(QUADROTOR, overrides={"quadrotor.model.mass_kgg": 0.5})


def test_override_past_the_end_of_an_array_is_an_error():
    with pytest.raises(flatbed.FlatbedError, match=r"faults\[3\]"):
        flatbed.run(QUADROTOR, overrides={"faults[3].amplitude": 0.1})


def test_override_of_an_unsupported_type_is_an_error():
    with pytest.raises(flatbed.FlatbedError, match="seed"):
        flatbed.run(QUADROTOR, overrides={"seed": object()})


def test_bad_value_is_an_error_naming_file_key_and_line(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text(QUADROTOR.read_text().replace("dt_s = 0.01", "dt_s = -0.01"))
    with pytest.raises(flatbed.FlatbedError) as e:
        flatbed.run(f)
    msg = str(e.value)
    assert str(f) in msg and "dt_s" in msg and "line" in msg


def test_missing_file_is_an_error_not_a_crash():
    with pytest.raises(flatbed.FlatbedError, match="no such scenario file"):
        flatbed.run("does/not/exist.toml")
    assert issubclass(flatbed.FlatbedError, Exception)


def test_design_of_another_system_is_refused(quad_design):
    tank = QUADROTOR.parent / "three-tank.toml"
    with pytest.raises(flatbed.FlatbedError, match="design"):
        flatbed.run(tank, design=quad_design)


def test_design_holds_thresholds_and_table_and_round_trips(tmp_path, quad_design):
    th = quad_design.thresholds
    assert len(th["residuals"]) == len(th["values"]) > 0
    assert all(v > 0 for v in th["values"])
    table = quad_design.table
    assert len(table["cells"]) == len(table["faults"])
    assert all(len(row) == len(table["residuals"]) for row in table["cells"])
    assert quad_design.system == "quadrotor"
    p = tmp_path / "d.json"
    quad_design.save(str(p))
    assert flatbed.Design.load(str(p)).to_dict() == quad_design.to_dict()


def test_design_seeds_are_checked():
    with pytest.raises(flatbed.FlatbedError, match="seeds"):
        flatbed.design(QUADROTOR, seeds=0)


def test_to_pandas_has_the_arrays(quad_run):
    pd = pytest.importorskip("pandas")
    df = quad_run.to_pandas()
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == list(quad_run.timeseries)
    np.testing.assert_array_equal(df["t_s"].to_numpy(), quad_run.timeseries["t_s"])


def test_the_gil_is_released_while_rust_runs(quad_design):
    """A Python thread keeps running while flatbed.run works in another."""
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    try:
        t0 = time.perf_counter()
        flatbed.run(QUADROTOR, design=quad_design)
        t1 = time.perf_counter()
    finally:
        stop.set()
        t.join()
    during = [x for x in ticks if t0 < x < t1]
    # With the GIL held for the whole call the thread could not tick at all.
    assert len(during) >= 10, (len(during), t1 - t0)


def test_run_with_pictures_draws_the_charts(tmp_path, quad_design):
    out = tmp_path / "pictures"
    r = flatbed.run(QUADROTOR, out=out, design=quad_design)
    assert r.out == out
    for chart in ["residuals.png", "states.png", "signature.png"]:
        p = out / "charts" / chart
        assert p.is_file() and p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", chart
