"""One copy of seaway's navigation environment as a Gymnasium environment."""

from __future__ import annotations

import json
from typing import Any, SupportsFloat

import gymnasium
import numpy as np
from gymnasium import spaces

from . import _core

#: What `info` carries every step (the episode so far); at the episode's end it also carries
#: `episode_metrics`, the per-episode object of `seaway eval --json`.
INFO_KEYS = ("fuel_t", "co2_t", "min_cpa_nm", "steps", "distance_nm", "outcome")


def make_spaces(
    sp: tuple[list[float], list[float], list[int], float, float, list[float], list[float]],
) -> tuple[spaces.Dict, spaces.Box]:
    """The observation (`state`, `image`) and action spaces from the Rust side's bounds."""
    s_lo, s_hi, shape, i_lo, i_hi, a_lo, a_hi = sp
    obs = spaces.Dict(
        {
            "state": spaces.Box(
                np.asarray(s_lo, dtype=np.float32), np.asarray(s_hi, dtype=np.float32), dtype=np.float32
            ),
            "image": spaces.Box(i_lo, i_hi, shape=tuple(shape), dtype=np.float32),
        }
    )
    act = spaces.Box(np.asarray(a_lo, dtype=np.float32), np.asarray(a_hi, dtype=np.float32), dtype=np.float32)
    return obs, act


def check_action(action: Any, n: int | None = None) -> np.ndarray:
    """`action` as float32 of shape (2,) (or (n, 2)); a clear ValueError otherwise."""
    a = np.asarray(action, dtype=np.float32)
    want = (2,) if n is None else (n, 2)
    if a.shape != want:
        raise ValueError(
            f"action has shape {a.shape}; the action space wants {want}: heading change (deg), speed through water (kn)"
        )
    return np.ascontiguousarray(a)


class SeawayEnv(gymnasium.Env):
    """seaway's environment (`crates/seaway-sim`) for Gymnasium.

    Observation: a `Dict` of `state` (the 9-value state, float32) and `image` (the 3×64×64
    traffic image, float32, channel-major as in Rust). Action: `Box` of the heading change
    (degrees) and the speed through water (knots), clipped to the ship's limits. Reward,
    termination and truncation are the Rust environment's, bit for bit.

    Seeding: `reset(seed=s)` plays traffic realisation `s`; `reset()` draws the next
    realisation from the environment's `np_random`. `options={"episode": e}` sets the
    curriculum's episode index (the arrival threshold ω(e)); by default the index counts the
    episodes this environment has started, so the curriculum runs as in `seaway train`.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 6}

    def __init__(
        self,
        scenario: str = "case1",
        fuel_model: str | None = None,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r}: seaway renders 'rgb_array' only")
        self._env = _core.Env(str(scenario), None if fuel_model is None else str(fuel_model))
        self.observation_space, self.action_space = make_spaces(self._env.spaces())
        self.render_mode = render_mode
        self._episodes = 0
        self._traffic_seed: int | None = None

    def prewarm(self) -> None:
        """Builds every traffic realisation the scenario plays (its `seed_pool`) now, in
        parallel: the first reset of each would otherwise generate its own (about 0.5 s)."""
        self._env.prewarm()

    def _obs(self) -> tuple[np.ndarray, np.ndarray]:
        return (
            np.empty(self.observation_space["state"].shape, dtype=np.float32),
            np.empty(self.observation_space["image"].shape, dtype=np.float32),
        )

    def _info(self) -> dict[str, Any]:
        info = dict(zip(INFO_KEYS, self._env.progress()))
        info["traffic_seed"] = self._traffic_seed
        return info

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None:
            if seed < 0:
                raise ValueError(f"seed {seed}: a traffic seed is a non-negative integer")
            traffic = int(seed)
        else:
            traffic = int(self.np_random.integers(0, 2**31 - 1))
        episode = self._episodes
        if options and "episode" in options:
            episode = int(options["episode"])
        state, image = self._obs()
        self._env.reset(traffic, episode, state, image)
        self._episodes += 1
        self._traffic_seed = traffic
        return {"state": state, "image": image}, self._info()

    def step(
        self, action: Any
    ) -> tuple[dict[str, np.ndarray], SupportsFloat, bool, bool, dict[str, Any]]:
        a = check_action(action)
        state, image = self._obs()
        reward, terminated, truncated = self._env.step(a.tolist(), state, image)
        info = self._info()
        if terminated or truncated:
            info["episode_metrics"] = json.loads(self._env.metrics_json())
        return {"state": state, "image": image}, reward, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        h, w, rgb = self._env.render()
        return np.frombuffer(rgb, dtype=np.uint8).reshape(h, w, 3).copy()
