"""Stable-Baselines3 and RLlib on seaway's Gymnasium environments (bench/gym_sb3_rllib.sh runs
it; torch, stable-baselines3 and ray[rllib] come from its own virtual environment).

    python bench/gym_sb3_rllib.py sb3 [--steps 4096] [--envs 8]
    python bench/gym_sb3_rllib.py rllib [--envs 8]       (inside a network namespace)

Prints one JSON object: what ran, for how many steps, and how fast.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import gymnasium
import numpy as np

import seaway


def sb3(steps: int, n_envs: int) -> dict[str, Any]:
    import stable_baselines3
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_checker import check_env
    from stable_baselines3.common.vec_env import VecEnv, VecMonitor

    torch.set_num_threads(2)
    check_env(seaway.make("case1"), warn=True)

    class SeawayVecEnv(VecEnv):
        """seaway.VectorEnv (same-step autoreset, as SB3 expects) under SB3's VecEnv API."""

        def __init__(self, n: int) -> None:
            self.venv = seaway.VectorEnv(num_envs=n, autoreset_mode="same_step")
            super().__init__(n, self.venv.single_observation_space, self.venv.single_action_space)
            self._actions = None
            self._seed: int | None = None

        def reset(self):
            obs, _ = self.venv.reset(seed=self._seed)
            self._seed = None
            return obs

        def step_async(self, actions) -> None:
            self._actions = np.asarray(actions, dtype=np.float32)

        def step_wait(self):
            obs, r, te, tr, infos = self.venv.step(self._actions)
            done = te | tr
            out = [{} for _ in range(self.num_envs)]
            for i in np.flatnonzero(done):
                out[i]["terminal_observation"] = infos["final_obs"][i]
                out[i]["TimeLimit.truncated"] = bool(tr[i] and not te[i])
            return obs, r.astype(np.float32), done, out

        def close(self) -> None:
            self.venv.close()

        def seed(self, seed=None):
            self._seed = seed
            return [seed]

        def get_attr(self, attr_name, indices=None):
            return [getattr(self.venv, attr_name)] * len(self._idx(indices))

        def set_attr(self, attr_name, value, indices=None) -> None:
            setattr(self.venv, attr_name, value)

        def env_method(self, method_name, *args, indices=None, **kwargs):
            raise NotImplementedError(method_name)

        def env_is_wrapped(self, wrapper_class, indices=None):
            return [False] * len(self._idx(indices))

        def _idx(self, indices):
            return range(self.num_envs) if indices is None else list(np.atleast_1d(indices))

    kw = dict(n_steps=256, batch_size=128, n_epochs=2, seed=0, device="cpu", verbose=0)
    t0 = time.perf_counter()
    PPO("MultiInputPolicy", gymnasium.make("seaway/Case1-v0"), **kw).learn(total_timesteps=steps)
    single_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    PPO("MultiInputPolicy", VecMonitor(SeawayVecEnv(n_envs)), **kw).learn(total_timesteps=steps)
    vec_s = time.perf_counter() - t0
    return {
        "sb3": stable_baselines3.__version__, "torch": torch.__version__,
        "check_env": "passed", "policy": "MultiInputPolicy", "settings": kw | {"total_timesteps": steps},
        "single_env_s": single_s, "single_env_steps_per_s": steps / single_s,
        "vector_envs": n_envs, "vector_env_s": vec_s, "vector_env_steps_per_s": steps / vec_s,
    }


def rllib(n_envs: int) -> dict[str, Any]:
    import ray
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.connectors.env_to_module import FlattenObservations

    def make(ctx):
        import seaway as sw  # the env runners are processes of their own

        if "num_envs" in ctx:
            return sw.VectorEnv(num_envs=ctx["num_envs"], scenario="case1")
        return sw.SeawayEnv(scenario="case1")

    from ray.tune.registry import register_env

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    register_env("seaway_case1", make)
    config = (
        PPOConfig()
        .environment(env="seaway_case1")
        .env_runners(
            num_env_runners=2,
            num_envs_per_env_runner=n_envs,
            gym_env_vectorize_mode=gymnasium.VectorizeMode.VECTOR_ENTRY_POINT,
            env_to_module_connector=lambda env, spaces=None, device=None: FlattenObservations(),
            rollout_fragment_length=64,
        )
        .training(train_batch_size_per_learner=2 * n_envs * 64, minibatch_size=128, num_epochs=1)
    )
    algo = config.build_algo()
    t0 = time.perf_counter()
    result = algo.train()
    s = time.perf_counter() - t0
    env_steps = result["env_runners"]["num_env_steps_sampled_lifetime"]
    algo.stop()
    ray.shutdown()
    return {
        "ray": ray.__version__, "api_stack": "new (RLModule, EnvRunner)", "env_runners": 2,
        "envs_per_env_runner": n_envs, "vectorize_mode": "VECTOR_ENTRY_POINT (seaway.VectorEnv)",
        "iterations": 1, "iteration_s": s, "env_steps": env_steps,
    }


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("what", choices=["sb3", "rllib"])
    p.add_argument("--steps", type=int, default=4096)
    p.add_argument("--envs", type=int, default=8)
    a = p.parse_args()
    r = sb3(a.steps, a.envs) if a.what == "sb3" else rllib(a.envs)
    print(json.dumps(r, indent=2))


if __name__ == "__main__":
    main()
