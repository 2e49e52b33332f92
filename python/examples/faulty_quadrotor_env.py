"""The Gymnasium environment: a random agent offsets the reference while faults are injected;
prints what the FTC layer isolated against the true fault, and the steps per second.

    python python/examples/faulty_quadrotor_env.py   # needs gymnasium
"""

import time

import gymnasium as gym
import numpy as np

import flatbed.gym  # noqa: F401  (registers flatbed/FaultyQuadrotor-v0)

env = gym.make("flatbed/FaultyQuadrotor-v0", action_mode="reference", max_offset_m=0.05)
steps, t0 = 0, time.perf_counter()
for episode in range(3):
    obs, info = env.reset(seed=episode)
    done, ret = False, 0.0
    while not done:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        ret += reward
        steps += 1
        done = terminated or truncated
    fault = info["fault"]
    print(
        f"episode {episode}: fault {fault and fault['label']} "
        f"({fault and fault['target']} {fault and round(fault['amplitude'], 3)}), "
        f"isolated {info['isolated']}, return {ret:.1f}"
    )
print(f"{steps / (time.perf_counter() - t0):.0f} steps/s")
