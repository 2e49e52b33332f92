"""flatbed.systems, flatbed.flatness and flatbed.isolability as data."""

import pytest

import flatbed

from conftest import ROOT


def test_systems_are_the_built_in_ones_with_units_and_scenarios():
    systems = flatbed.systems()
    ids = [s["id"] for s in systems]
    assert {"three-tank", "quadrotor", "car", "ducted-fan"} <= set(ids)
    for s in systems:
        assert (ROOT / s["scenario"]).is_file(), s["scenario"]
        assert s["states"] and s["inputs"]
        assert all(x["name"] and "unit" in x for x in s["states"] + s["inputs"])
        state_names = {x["name"] for x in s["states"]}
        for st in s["sets"]:
            assert set(st["reads"]) <= state_names
        names = [r["name"] for r in s["residuals"]]
        assert len(names) == len(set(names))
        # One hypothesis per monitored sensor and actuator, labelled Fx<i> / Fu<l>.
        for h in s["hypotheses"]:
            prefix = {"sensor": "Fx", "actuator": "Fu"}[h["site"]]
            assert h["label"].startswith(prefix)
        assert s["fidelities"][0]["name"] == "analytical"
    quad = systems[ids.index("quadrotor")]
    assert len(quad["states"]) == 12 and len(quad["inputs"]) == 4
    assert "mass" in [m["name"] for m in quad["mismatch"]]
    # The wind's channels and the sensor that tells them from a tilt-sensor bias.
    forces = {d["name"]: d for d in quad["disturbances"]}
    assert forces["force_x"]["unit"] == "N" and forces["force_x"]["frame"] == "world"
    assert all(d["scale"] > 0 for d in quad["disturbances"])
    accel = [c for c in quad["candidate_sensors"] if c["name"] == "accelerometer"]
    assert accel and len(accel[0]["outputs"]) == len(accel[0]["units"]) == 3
    tank = systems[ids.index("three-tank")]
    assert "leak_1" in [d["name"] for d in tank["disturbances"]]


def test_flatness_finds_the_systems_own_sets_flat():
    for s in flatbed.systems():
        if s["id"] not in ("three-tank", "car"):
            continue
        report = flatbed.flatness(s["id"], samples=6, max_order=4)
        rows = {r["candidate"]: r for r in report["candidates"]}
        for st in s["sets"]:
            # A set whose outputs are states is listed as that subset of states.
            label = st["name"] if st["name"] in rows else "(" + ", ".join(st["reads"]) + ")"
            assert rows[label]["flat"], (s["id"], st["name"])
            assert rows[label]["order"] >= 1
        assert report["text"]


def test_flatness_rejects_bad_settings_and_systems():
    with pytest.raises(flatbed.FlatbedError, match="max_order"):
        flatbed.flatness("car", max_order=0)
    with pytest.raises(flatbed.FlatbedError, match="no system"):
        flatbed.flatness("submarine")


def test_isolability_classes_partition_the_faults():
    study = flatbed.isolability("three-tank")
    sets = [c["sets"] for c in study["cases"]]
    assert sets == [["alpha"], ["beta"], ["alpha", "beta"]] or len(sets) >= 2
    for case in study["cases"]:
        rep = case["report"]
        members = [f for c in rep["classes"] for f in c]
        assert sorted(members) == sorted(rep["faults"])
        for f, iso in zip(rep["faults"], rep["isolable"]):
            # Isolable exactly when it is detectable and alone in its class.
            alone = [f] in rep["classes"]
            det = rep["detectable"][rep["faults"].index(f)]
            assert iso == (det and alone)
        assert len(case["table"]["cells"]) == len(case["table"]["faults"])
    # Both sets together isolate every fault (the thesis' case B).
    assert all(study["cases"][-1]["report"]["isolable"])
    assert study["mso"]["msos"]


def test_isolability_of_a_chosen_combination():
    study = flatbed.isolability("three-tank", sets=[["alpha"]])
    assert [c["sets"] for c in study["cases"]] == [["alpha"]]
    with pytest.raises(flatbed.FlatbedError):
        flatbed.isolability("three-tank", sets=[["gamma"]])
