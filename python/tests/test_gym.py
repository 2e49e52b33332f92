"""flatbed.gym.FaultyQuadrotor: a valid Gymnasium environment whose steps are flatbed's ticks."""

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import flatbed  # noqa: E402
import flatbed.gym  # noqa: E402,F401  (registers the environment)
from gymnasium.utils.env_checker import check_env  # noqa: E402


@pytest.fixture(scope="module")
def env():
    return flatbed.gym.FaultyQuadrotor(action_mode="reference")


@pytest.mark.parametrize("mode", ["reference", "inputs"])
def test_passes_the_gymnasium_checker(mode):
    e = gym.make("flatbed/FaultyQuadrotor-v0", action_mode=mode).unwrapped
    check_env(e, skip_render_check=True)


def test_zero_offsets_step_exactly_the_run_flatbed_makes(env):
    obs, info = env.reset(seed=3)
    overrides = env.episode_overrides
    observed = [obs[:12]]
    isolated = info["isolated"]
    zero = np.zeros(env.action_space.shape)
    while True:
        obs, reward, terminated, truncated, info = env.step(zero)
        assert reward <= 0.0
        if terminated or truncated:
            break
        observed.append(obs[:12])
        isolated = info["isolated"]
    r = flatbed.run(env.scenario, design=env.design, overrides=overrides)
    names = [s["name"] for s in r.summary["header"]["states"]]
    measured = np.column_stack([r.timeseries[f"meas_{n}"] for n in names])
    np.testing.assert_array_equal(np.array(observed), measured)
    assert truncated and info["exit"] == r.summary["exit"]
    assert isolated == r.summary["isolated"]


def test_same_seed_same_episode_and_info_has_the_true_fault(env):
    a = env.reset(seed=11)
    steps_a = [env.step(np.full(3, 0.1))[0] for _ in range(50)]
    b = env.reset(seed=11)
    steps_b = [env.step(np.full(3, 0.1))[0] for _ in range(50)]
    np.testing.assert_array_equal(a[0], b[0])
    assert a[1] == b[1]
    np.testing.assert_array_equal(np.array(steps_a), np.array(steps_b))
    faults = [env.reset(seed=s)[1]["fault"] for s in range(20)]
    drawn = [f for f in faults if f is not None]
    assert drawn
    for f in drawn:
        lo, hi = flatbed.gym.DEFAULT_FAULTS[f["target"]]
        assert lo <= abs(f["amplitude"]) <= hi
        assert 40.0 <= f["onset_s"] <= 60.0
        assert f["profile"] in ("step", "ramp") and f["label"].startswith("F")


def test_a_large_thrust_fault_is_isolated_as_the_thrust_actuator():
    e = flatbed.gym.FaultyQuadrotor(
        action_mode="reference",
        faults={"u1": (1.5, 1.5)},
        fault_free_probability=0.0,
        ramp_probability=0.0,
        mass_mismatch=0.0,
    )
    obs, info = e.reset(seed=1)
    assert info["fault"]["label"] == "Fu1"
    zero = np.zeros(3)
    done = False
    while not done:
        obs, _, term, trunc, info = e.step(zero)
        done = term or trunc
    assert info["isolated"] == "Fu1"


def test_bad_actions_and_steps_after_the_end_are_errors():
    e = flatbed.gym.FaultyQuadrotor(action_mode="inputs")
    e.reset(seed=0)
    with pytest.raises(flatbed.FlatbedError, match="inputs"):
        e.step(np.zeros(3))
    with pytest.raises(flatbed.FlatbedError, match="finite"):
        e.step(np.array([np.nan, 0.0, 0.0, 0.0]))
    with pytest.raises(flatbed.FlatbedError, match="action_mode"):
        flatbed.gym.FaultyQuadrotor(action_mode="torques")
    short = flatbed.gym.FaultyQuadrotor(
        scenario=flatbed._flatbed.builtin_scenario("quadrotor").replace(
            "duration_s = 80.0", "duration_s = 3.0"
        ),
        action_mode="reference",
        onset_s=(2.5, 2.8),
    )
    short.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = short.step(np.zeros(3))
        done = term or trunc
    with pytest.raises(flatbed.FlatbedError, match="ended"):
        short.step(np.zeros(3))
