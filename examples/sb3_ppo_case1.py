"""Train Stable-Baselines3 PPO on seaway's case 1 for a few thousand steps, then sail one
greedy episode and print its metrics.

    pip install ./python stable-baselines3      # torch comes with it
    python examples/sb3_ppo_case1.py [--steps 4096]

The observation is a Dict of the 9-value state and the 3×64×64 traffic image, so the policy is
SB3's MultiInputPolicy. A few thousand steps show the loop working; the paper's agents train
for hundreds of episodes (`seaway train`, `seaway experiment`).
"""

import argparse
import json

import gymnasium
from stable_baselines3 import PPO

import seaway  # noqa: F401  (registers seaway/Case1-v0 … Case3-v0)


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--steps", type=int, default=4096)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    env = gymnasium.make("seaway/Case1-v0")
    model = PPO("MultiInputPolicy", env, n_steps=512, batch_size=128, n_epochs=4, seed=a.seed, device="cpu")
    model.learn(total_timesteps=a.steps)
    obs, info = env.reset(seed=1_000_000)  # a traffic realisation training never met
    done = False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        done = terminated or truncated
    m = info["episode_metrics"]
    print(json.dumps({k: m[k] for k in ("outcome", "ar", "afc", "co2_t", "min_cpa_nm", "steps", "distance_nm")}, indent=2))


if __name__ == "__main__":
    main()
