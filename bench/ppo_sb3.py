"""Stable-Baselines3 PPO and a plain PyTorch PPO update on the paper's network, at the settings
`seaway bench ppo` uses, for a side-by-side throughput figure.

    python bench/ppo_sb3.py N_STEPS BATCH_SIZE EPOCHS THREADS ROLLOUTS [ENVS]

N_STEPS is per environment copy, as SB3 and `seaway bench ppo --envs` count it: a rollout holds
N_STEPS x ENVS samples. SB3 steps ENVS copies through a `DummyVecEnv` (one batched forward per
step for all copies), the plain loop updates on a rollout of the same size.

SB3 steps a Gymnasium stand-in with the navigation task's spaces (9-value state, 3x64x64
image, 2 actions) whose step costs nearly nothing, so the SB3 figure is an upper bound on what
SB3 would reach with the real environment behind it. Prints one JSON object.
"""
import json
import sys
import time

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn

n_steps, batch, epochs, threads, rollouts = (int(a) for a in sys.argv[1:6])
n_envs = int(sys.argv[6]) if len(sys.argv) > 6 else 1
torch.set_num_threads(threads)


class PaperTrunk(nn.Module):
    """Depthwise 3x3/2 -> pointwise 16, ReLU, depthwise 3x3/2 -> pointwise 32, ReLU, flatten
    -> 64; state -> 64 -> 64; concat -> 64 tanh (seaway's nets.rs)."""

    def __init__(self):
        super().__init__()
        self.img = nn.Sequential(
            nn.Conv2d(3, 3, 3, 2, 1, groups=3), nn.Conv2d(3, 16, 1), nn.ReLU(),
            nn.Conv2d(16, 16, 3, 2, 1, groups=16), nn.Conv2d(16, 32, 1), nn.ReLU(),
            nn.Flatten(), nn.Linear(32 * 16 * 16, 64), nn.ReLU())
        self.state = nn.Sequential(nn.Linear(9, 64), nn.ReLU(), nn.Linear(64, 64), nn.ReLU())
        self.joint = nn.Sequential(nn.Linear(128, 64), nn.Tanh())

    def forward(self, state, image):
        return self.joint(torch.cat([self.state(state), self.img(image)], 1))


class NavStandIn(gym.Env):
    observation_space = gym.spaces.Dict({
        "state": gym.spaces.Box(-1.05, 1.05, (9,), np.float32),
        "image": gym.spaces.Box(0.0, 1.0, (3, 64, 64), np.float32)})
    action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self._obs(), {}

    def _obs(self):
        img = np.zeros((3, 64, 64), np.float32)
        img[:, self.t % 64, (3 * self.t) % 64] = 0.5
        st = np.full(9, (self.t % 100) / 100.0, np.float32)
        return {"state": st, "image": img}

    def step(self, action):
        self.t += 1
        return self._obs(), float(-np.abs(action).sum()), self.t >= 130, False, {}


def sb3():
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

    class Extractor(BaseFeaturesExtractor):
        def __init__(self, space):
            super().__init__(space, features_dim=64)
            self.trunk = PaperTrunk()

        def forward(self, obs):
            return self.trunk(obs["state"], obs["image"])

    env = DummyVecEnv([NavStandIn] * n_envs)
    model = PPO("MultiInputPolicy", env, n_steps=n_steps, batch_size=batch,
                n_epochs=epochs, device="cpu", verbose=0,
                policy_kwargs=dict(features_extractor_class=Extractor,
                                   share_features_extractor=False,
                                   net_arch=dict(pi=[], vf=[])))
    spent = {"train": 0.0}
    inner = model.train

    def timed():
        t = time.perf_counter()
        inner()
        spent["train"] += time.perf_counter() - t

    model.train = timed
    t = time.perf_counter()
    steps = n_steps * n_envs * rollouts
    model.learn(total_timesteps=steps)
    total = time.perf_counter() - t
    samples = steps * epochs
    return {"env_steps_per_s": steps / total,
            "update_samples_per_s": samples / spent["train"],
            "update_share": spent["train"] / total}


def plain_torch():
    """The same PPO loss and Adam updates in a bare loop over random batches."""
    actor, critic = PaperTrunk(), PaperTrunk()
    mean, value = nn.Linear(64, 2), nn.Linear(64, 1)
    log_std = nn.Parameter(torch.zeros(2))
    params = [*actor.parameters(), *critic.parameters(), *mean.parameters(),
              *value.parameters(), log_std]
    opt = torch.optim.Adam(params, lr=3e-4, eps=1e-5)
    n = n_steps * n_envs
    states = torch.rand(n, 9)
    images = (torch.rand(n, 3, 64, 64) > 0.995).float()
    acts, old_lp = torch.randn(n, 2), torch.randn(n)
    adv, ret = torch.randn(n), torch.randn(n)
    t = time.perf_counter()
    for _ in range(epochs):
        perm = torch.randperm(n)
        for i in range(0, n, batch):
            b = perm[i:i + batch]
            m = mean(actor(states[b], images[b]))
            dist = torch.distributions.Normal(m, log_std.exp())
            lp = dist.log_prob(acts[b]).sum(1)
            ratio = (lp - old_lp[b]).exp()
            a = adv[b]
            pl = -torch.min(ratio * a, ratio.clamp(0.8, 1.2) * a).mean()
            vl = (value(critic(states[b], images[b])).squeeze(1) - ret[b]).pow(2).mean()
            loss = pl + 0.5 * vl
            opt.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(params, 0.5)
            opt.step()
    return {"update_samples_per_s": n * epochs / (time.perf_counter() - t)}


out = {"torch": torch.__version__, "threads": threads, "n_steps": n_steps, "envs": n_envs,
       "batch_size": batch, "epochs": epochs}
out["plain_torch"] = plain_torch()
out["sb3"] = sb3()
print(json.dumps(out))
