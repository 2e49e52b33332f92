"""A Gymnasium environment with faults: the quadrotor's closed loop, its FTC layer on board.

    >>> import gymnasium as gym
    >>> import flatbed.gym  # registers flatbed/FaultyQuadrotor-v0
    >>> env = gym.make("flatbed/FaultyQuadrotor-v0", action_mode="reference")
    >>> obs, info = env.reset(seed=1)
    >>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

Each episode draws a fault (target, size, onset, profile: step or ramp; or none) and a
mass mismatch from distributions set at construction, seeded by ``reset(seed=...)``. The FTC
design is made once, at construction, on the nominal analytical model (as flatbed always
does), and the fault-tolerant layer runs on board in every step: it detects, isolates,
estimates and reconfigures as in ``flatbed.run``.

Observation (float64): the measured state (12: x, y, z m; vx, vy, vz m/s; ψ, θ, φ rad;
ψ̇, θ̇, φ̇ rad/s), the residuals divided by their thresholds, the residuals firing now (0/1),
the isolation result one-hot over the hypotheses, reconfiguration in force (0/1).

Action: ``action_mode="inputs"``: the four inputs (thrust N, three angular accelerations
rad/s²) within the actuators' limits, replacing the on-board LQR; ``"reference"``: offsets of
the reference position (x, y, z m) that the on-board LQR tracks, within ±``max_offset_m``.

Reward: minus the distance of the true position from the reference position, m (per step).
``terminated``: the plant failed (crashed or diverged); ``truncated``: the scenario's duration
was reached. ``info``: the true fault (``fault``: target, label, amplitude, onset, profile, or
``None``), the mismatch, and the FTC layer's isolation now (``isolated``).
"""

from __future__ import annotations

import os
from typing import Any, Dict, Optional, Tuple

import numpy as np

import gymnasium as gym
from gymnasium import spaces

from . import _flatbed
from . import design as _design

#: Default fault sizes per target (additive, in the signal's units): (smallest, largest)
#: magnitude; the sign is drawn too.
DEFAULT_FAULTS: Dict[str, Tuple[float, float]] = {
    "x": (0.3, 1.5),
    "y": (0.3, 1.5),
    "z": (0.3, 1.5),
    "theta": (0.02, 0.08),
    "phi": (0.02, 0.08),
    "u1": (0.5, 1.5),
}


class FaultyQuadrotor(gym.Env):
    """The quadrotor with faults injected, detected, isolated and hidden in the loop.

    Args:
        scenario: a quadrotor scenario (path or TOML text); default the built-in one.
        fidelity: ``"analytical"`` or ``"rapier"`` (the rigid-body plant).
        action_mode: ``"inputs"`` or ``"reference"`` (see the module doc).
        faults: target → (smallest, largest) additive magnitude; default ``DEFAULT_FAULTS``.
        fault_free_probability: chance of an episode without a fault.
        onset_s: (earliest, latest) onset, s.
        ramp_probability: chance that the fault ramps in (over 1–5 s) instead of stepping.
        mass_mismatch: the plant's mass is off the model's by a uniform draw in ±this
            (relative).
        max_offset_m: bound of the reference offsets in ``"reference"`` mode, m.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        scenario: Optional[str] = None,
        *,
        fidelity: str = "analytical",
        action_mode: str = "reference",
        faults: Optional[Dict[str, Tuple[float, float]]] = None,
        fault_free_probability: float = 0.2,
        onset_s: Tuple[float, float] = (40.0, 60.0),
        ramp_probability: float = 0.3,
        mass_mismatch: float = 0.1,
        max_offset_m: float = 1.0,
    ) -> None:
        if action_mode not in ("inputs", "reference"):
            raise _flatbed.FlatbedError(
                f"action_mode `{action_mode}`: expected `inputs` or `reference`"
            )
        self._scenario = (
            os.fspath(scenario) if scenario is not None else _flatbed.builtin_scenario("quadrotor")
        )
        if os.path.isfile(self._scenario):
            with open(self._scenario, encoding="utf-8") as f:
                self._scenario = f.read()
        self._fidelity = fidelity
        self._mode = action_mode
        self._faults = dict(DEFAULT_FAULTS if faults is None else faults)
        self._p_free = float(fault_free_probability)
        self._onset = (float(onset_s[0]), float(onset_s[1]))
        self._p_ramp = float(ramp_probability)
        self._mass = float(mass_mismatch)
        # The design on the nominal analytical model, once (no faults, no mismatch).
        self._design = _design(self._scenario, overrides={"fidelity": fidelity, "faults": []})
        self._loop = _flatbed.Loop(
            self._scenario, self._design, {"fidelity": fidelity, "faults": []}
        )
        header = self._loop.header
        if header["system"] != "quadrotor":
            raise _flatbed.FlatbedError(
                f"FaultyQuadrotor runs quadrotor scenarios, not `{header['system']}`"
            )
        self._states = [s["name"] for s in header["states"]]
        self._position = [self._states.index(n) for n in ("x", "y", "z")]
        nx, nr = len(header["states"]), len(header["residuals"])
        nh = len(header["hypotheses"])
        self.observation_space = spaces.Box(
            -np.inf, np.inf, shape=(nx + 2 * nr + nh + 1,), dtype=np.float64
        )
        if action_mode == "inputs":
            lo, hi = self._loop.input_limits
            self.action_space = spaces.Box(np.array(lo), np.array(hi), dtype=np.float64)
        else:
            self.action_space = spaces.Box(
                -max_offset_m, max_offset_m, shape=(len(self._position),), dtype=np.float64
            )
        self._offset = np.zeros(nx)
        self._fault: Optional[Dict[str, Any]] = None
        self._mass_drawn = 0.0
        self._overrides: Dict[str, Any] = {}

    @property
    def scenario(self) -> str:
        """The base scenario (TOML text) every episode changes by overrides."""
        return self._scenario

    @property
    def design(self) -> "_flatbed.Design":
        """The FTC design every episode runs with."""
        return self._design

    @property
    def episode_overrides(self) -> Dict[str, Any]:
        """This episode's draws as ``flatbed.run`` overrides (fault, mismatch, noise seed):
        ``flatbed.run(env.scenario, design=env.design, overrides=...)`` makes the same run
        with the on-board controller alone."""
        return dict(self._overrides)

    def _draw(self) -> Tuple[Dict[str, Any], Optional[Dict[str, Any]], float]:
        rng = self.np_random
        mass = float(rng.uniform(-self._mass, self._mass)) if self._mass > 0 else 0.0
        overrides: Dict[str, Any] = {
            "fidelity": self._fidelity,
            "quadrotor.mass_mismatch": mass,
            "seed": int(rng.integers(0, 2**62)),
        }
        fault: Optional[Dict[str, Any]] = None
        targets = sorted(self._faults)
        if targets and rng.uniform() >= self._p_free:
            target = targets[int(rng.integers(len(targets)))]
            lo, hi = self._faults[target]
            amplitude = float(rng.uniform(lo, hi)) * (1.0 if rng.uniform() < 0.5 else -1.0)
            fault = {
                "target": target,
                "kind": "additive",
                "amplitude": amplitude,
                "onset_s": float(rng.uniform(*self._onset)),
            }
            if rng.uniform() < self._p_ramp:
                fault["ramp_s"] = float(rng.uniform(1.0, 5.0))
        overrides["faults"] = [] if fault is None else [fault]
        return overrides, fault, mass

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[np.ndarray, Dict[str, Any]]:
        super().reset(seed=seed)
        overrides, fault, mass = self._draw()
        self._loop = _flatbed.Loop(self._scenario, self._design, overrides)
        self._overrides = overrides
        if fault is not None:
            injected = self._loop.header["faults"][0]
            fault = dict(fault, label=injected["label"], profile="ramp" if "ramp_s" in fault else "step")
        self._fault, self._mass_drawn = fault, mass
        return self._loop.observe(), self._new_info("none", 0.0)

    def _new_info(self, isolated: str, t_s: float) -> Dict[str, Any]:
        # A new dict (and fault dict) every call: callers keep what they are given.
        fault = None if self._fault is None else dict(self._fault)
        return {
            "fault": fault,
            "mass_mismatch": self._mass_drawn,
            "isolated": isolated,
            "t_s": t_s,
        }

    def step(self, action: Any) -> Tuple[np.ndarray, float, bool, bool, Dict[str, Any]]:
        a = np.asarray(action, dtype=np.float64)
        if self._mode == "reference":
            self._offset[self._position] = a
            obs, err, iso, exit_ = self._loop.step(self._offset, "reference")
        else:
            obs, err, iso, exit_ = self._loop.step(a, "inputs")
        info = self._new_info(self._loop.isolated_label(iso), self._loop.t_s)
        terminated = truncated = False
        if exit_ is not None:
            info["exit"] = exit_
            if exit_.get("status") == "completed":
                truncated = True
            else:
                terminated = True
        return obs, -err, terminated, truncated, info


def _register() -> None:
    if "flatbed/FaultyQuadrotor-v0" not in gym.envs.registry:
        gym.register(id="flatbed/FaultyQuadrotor-v0", entry_point="flatbed.gym:FaultyQuadrotor")


_register()

__all__ = ["DEFAULT_FAULTS", "FaultyQuadrotor"]
