"""flatbed.flat_maps: the flat maps as numpy functions, and planning with them in
python-control's flatsys."""

import numpy as np
import pytest

import flatbed


def test_maps_reproduce_the_runs_reference(quad_run: flatbed.Run) -> None:
    """The reference states and feedforward inputs of a run are the reverse map of the
    reference's flag; the forward map of them gives a flag whose reverse map returns them."""
    maps = flatbed.flat_maps("quadrotor")
    assert (maps.system, maps.flag_len) == ("quadrotor", 5)
    ts = quad_run.timeseries
    for i in (0, len(ts["t_s"]) // 3, len(ts["t_s"]) // 2):
        x = np.array([ts[f"ref_{n}"][i] for n in maps.states])
        u = np.array([ts[f"ff_{n}"][i] for n in maps.inputs])
        zflag = maps.forward(x, u)
        assert len(zflag) == len(maps.inputs)
        assert all(z.shape == (maps.flag_len,) for z in zflag)
        x2, u2 = maps.reverse(zflag)
        np.testing.assert_allclose(x2, x, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(u2, u, rtol=1e-9, atol=1e-9)
        # The flat outputs are x, y, z and ψ of the state.
        np.testing.assert_allclose([z[0] for z in zflag], x[[0, 1, 2, 6]], atol=1e-12)


def test_input_derivatives_move_only_the_orders_that_read_them() -> None:
    maps = flatbed.flat_maps("three-tank", "alpha")
    x, u = maps.reverse([[0.5, 2e-4, -1e-6], [0.4, -1e-4, 2e-6]])
    at_rest = maps.forward(x, u)
    moving = maps.forward(x, u, input_derivatives=[[1e-6, -2e-6]])
    for a, b in zip(at_rest, moving):
        assert a[0] == b[0] and a[1] == b[1]
    assert at_rest[0][2] != moving[0][2]


def test_parameters_come_from_the_scenario() -> None:
    light = flatbed.flat_maps("quadrotor")
    heavy = flatbed.flat_maps("quadrotor", overrides={"quadrotor.model.mass_kg": 0.6})
    hover = [[0.0, 0, 0, 0, 0], [0.0, 0, 0, 0, 0], [1.0, 0, 0, 0, 0], [0.0, 0, 0, 0, 0]]
    g = 9.81
    assert light.reverse(hover)[1][0] == pytest.approx(0.52 * g, rel=1e-12)
    assert heavy.reverse(hover)[1][0] == pytest.approx(0.6 * g, rel=1e-12)


def test_bad_arguments_are_flatbed_errors() -> None:
    with pytest.raises(flatbed.FlatbedError, match="no set `gamma`; its sets: alpha, beta"):
        flatbed.flat_maps("three-tank", "gamma")
    with pytest.raises(flatbed.FlatbedError, match="no system|unknown|known systems"):
        flatbed.flat_maps("four-tank")
    maps = flatbed.flat_maps("three-tank")
    with pytest.raises(flatbed.FlatbedError, match="the state x has 2 entries, the system has 3"):
        maps.forward([0.5, 0.4], [1e-5, 1e-5])
    with pytest.raises(flatbed.FlatbedError, match="must have 3 entries"):
        maps.reverse([[0.5, 0.0, 0.0], [0.4, 0.0]])
    with pytest.raises(flatbed.FlatbedError, match="overrides="):
        maps.forward([0.5, 0.45, 0.4], [1e-5, 1e-5], {"mass": 1.0})
    with pytest.raises(flatbed.FlatbedError, match="flat map singular: x1 - x3"):
        # Tanks 1 and 3 level at rest: no head between them, the map has no answer.
        maps.reverse([[0.4, 0.0, 0.0], [0.4, 0.0, 0.0]])


def test_python_control_plans_a_three_tank_move() -> None:
    """python-control's point_to_point plans a level change on flatbed's maps: the plan starts
    and ends at the equilibria asked for, and every planned state maps back to its flag."""
    fs = pytest.importorskip("control.flatsys")
    maps = flatbed.flat_maps("three-tank", "alpha")
    sys = maps.to_control()
    x0, u0 = maps.reverse([[0.50, 0, 0], [0.40, 0, 0]])
    xf, uf = maps.reverse([[0.55, 0, 0], [0.45, 0, 0]])
    traj = fs.point_to_point(sys, 1000.0, x0, u0, xf, uf, basis=fs.PolyFamily(6, 1000.0))
    t = np.linspace(0.0, 1000.0, 21)
    x, u = traj.eval(t)
    np.testing.assert_allclose(x[:, 0], x0, rtol=1e-8)
    np.testing.assert_allclose(x[:, -1], xf, rtol=1e-8)
    np.testing.assert_allclose(u[:, 0], u0, rtol=1e-6)
    np.testing.assert_allclose(u[:, -1], uf, rtol=1e-6)
    assert (np.diff(x[0]) >= -1e-12).all(), "x1 rises monotonically on a rest-to-rest move"
    for k in range(len(t)):
        again = maps.reverse(maps.forward(x[:, k], u[:, k]))
        np.testing.assert_allclose(again[0], x[:, k], rtol=1e-9)
