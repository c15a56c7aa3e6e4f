"""Many copies of seaway's environment stepped in Rust threads, as a Gymnasium vector env.

Gymnasium 1.x: next-step autoreset by default (`metadata["autoreset_mode"]`): after a copy's
episode ends, its next `step` resets it, ignoring its action, and returns the new episode's
first observation with reward 0 and neither flag set; `autoreset_mode="same_step"` resets it in
the step that ends it instead, the last observation in `infos["final_obs"]` and its info in
`infos["final_info"]` (what Stable-Baselines3's vector environments do). Gymnasium 0.29:
same-step autoreset, as that version defines it (`infos["final_observation"]`,
`infos["final_info"]`).
"""

from __future__ import annotations

import json
from typing import Any

import gymnasium
import numpy as np
from gymnasium.vector.utils import batch_space

from . import _core
from .envs import INFO_KEYS, check_action, make_spaces

GYMNASIUM_1 = int(gymnasium.__version__.split(".")[0]) >= 1

_MODES: dict[str, Any] = {"next_step": "NextStep", "same_step": "SameStep"}
if GYMNASIUM_1:
    try:
        from gymnasium.vector import AutoresetMode

        _MODES = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP}
    except ImportError:  # 1.0 has next-step autoreset only, and no enum for it
        pass


class VectorEnv(gymnasium.vector.VectorEnv):
    """`num_envs` copies of one scenario (`case1`… or a scenario TOML path), stepped in
    parallel in Rust with the GIL released, observations written straight into NumPy arrays.

    `reset(seed=s)` seeds copy i with traffic realisation `s + i` and the generator that draws
    the realisations of later episodes; each new episode's curriculum index is the number of
    episodes finished before it starts, as in `seaway train`. Every traffic realisation is
    built once, in parallel, when the environment is made.

    `copy=True` (Gymnasium's default) returns new arrays every step; `copy=False` writes every
    step into the same arrays (faster: no allocation and no page faults for the 3×64×64
    images; the caller copies what it keeps).
    """

    metadata: dict[str, Any] = {"render_modes": []}
    if GYMNASIUM_1:
        metadata = {"render_modes": [], "autoreset_mode": _MODES["next_step"]}

    def __init__(
        self,
        num_envs: int = 8,
        scenario: str = "case1",
        fuel_model: str | None = None,
        copy: bool = True,
        autoreset_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        if kwargs.get("render_mode") is not None:
            raise ValueError("the vector environment does not render; use one SeawayEnv")
        n = int(num_envs)
        mode = str(getattr(autoreset_mode, "name", autoreset_mode or "")).lower()
        mode = mode or ("next_step" if GYMNASIUM_1 else "same_step")
        if mode not in _MODES or (not GYMNASIUM_1 and mode != "same_step"):
            allowed = "next_step or same_step" if GYMNASIUM_1 else "same_step (Gymnasium 0.29)"
            raise ValueError(f"autoreset_mode {autoreset_mode!r}: seaway's vector env does {allowed}")
        self._same_step = mode == "same_step"
        if GYMNASIUM_1:
            self.metadata = {"render_modes": [], "autoreset_mode": _MODES[mode]}
        self._env = _core.VecEnv(str(scenario), n, None if fuel_model is None else str(fuel_model))
        single_obs, single_act = make_spaces(self._env.spaces())
        if GYMNASIUM_1:
            self.num_envs = n
            self.single_observation_space = single_obs
            self.single_action_space = single_act
            self.observation_space = batch_space(single_obs, n)
            self.action_space = batch_space(single_act, n)
        else:
            super().__init__(n, single_obs, single_act)
        self.render_mode = None
        self._state_shape = (n,) + single_obs["state"].shape
        self._image_shape = (n,) + single_obs["image"].shape
        self._rng = np.random.default_rng()
        self._finished = 0
        self._ended = np.zeros(n, dtype=bool)
        self._seeds = [0] * n
        self._copy = bool(copy)
        self._kept: tuple[np.ndarray, ...] | None = None
        self._env.prewarm()

    def _buffers(self) -> tuple[np.ndarray, np.ndarray]:
        return np.empty(self._state_shape, np.float32), np.empty(self._image_shape, np.float32)

    def _step_buffers(self) -> tuple[np.ndarray, ...]:
        """States, images, rewards, terminated, truncated: new ones, or the kept ones."""
        if self._copy or self._kept is None:
            n = self.num_envs
            bufs = self._buffers() + (
                np.empty(n, np.float64), np.empty(n, np.uint8), np.empty(n, np.uint8)
            )
            if not self._copy:
                self._kept = bufs
            return bufs
        return self._kept

    def _next_seeds(self, mask: np.ndarray) -> list[int]:
        for i in np.flatnonzero(mask):
            self._seeds[i] = int(self._rng.integers(0, 2**31 - 1))
        return list(self._seeds)

    def _episode_indices(self) -> list[int]:
        # Copies reset together start at the same index: the episodes finished so far.
        return [self._finished] * self.num_envs

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        n = self.num_envs
        if seed is None:
            self._next_seeds(np.ones(n, dtype=bool))
        else:
            seeds = [seed + i for i in range(n)] if isinstance(seed, int) else list(seed)
            if len(seeds) != n or any(s < 0 for s in seeds):
                raise ValueError(f"seed: {n} non-negative traffic seeds are needed, got {seeds}")
            self._rng = np.random.default_rng(seeds[0])
            self._seeds = [int(s) for s in seeds]
        episode = int(options["episode"]) if options and "episode" in options else self._finished
        states, images = self._buffers()
        self._env.reset([1] * n, list(self._seeds), [episode] * n, states, images)
        self._ended[:] = False
        return {"state": states, "image": images}, {}

    def _episode_infos(self, done: np.ndarray) -> dict[str, Any]:
        """Per-copy infos of the copies whose episode just ended, Gymnasium's dict of arrays
        with `_key` masks; `episode_metrics` without the track of positions."""
        infos: dict[str, Any] = {}
        if not done.any():
            return infos
        n = self.num_envs
        cols: dict[str, np.ndarray] = {k: np.zeros(n, dtype=object) for k in INFO_KEYS}
        cols["episode_metrics"] = np.zeros(n, dtype=object)
        for i in np.flatnonzero(done):
            for k, v in zip(INFO_KEYS, self._env.progress(int(i))):
                cols[k][i] = v
            cols["episode_metrics"][i] = json.loads(self._env.metrics_json(int(i)))
        for k, v in cols.items():
            infos[k] = v
            infos["_" + k] = done.copy()
        return infos

    def step(
        self, actions: Any
    ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        n = self.num_envs
        a = check_action(actions, n)
        states, images, rewards, term, trunc = self._step_buffers()
        if not self._same_step:
            reset = self._ended.copy()
            seeds = self._next_seeds(reset)
            self._env.step(
                a, reset.astype(np.uint8).tolist(), seeds, self._episode_indices(),
                states, images, rewards, term, trunc,
            )
            terminated, truncated = term.view(bool), trunc.view(bool)
            self._ended = terminated | truncated
            infos = self._episode_infos(self._ended)
            self._finished += int(self._ended.sum())
            return {"state": states, "image": images}, rewards, terminated, truncated, infos
        # Same-step: step every copy, then reset the ones that ended, in the same call.
        none = [0] * n
        self._env.step(a, none, list(self._seeds), [0] * n, states, images, rewards, term, trunc)
        terminated, truncated = term.view(bool), trunc.view(bool)
        done = terminated | truncated
        infos = self._episode_infos(done)
        if done.any():
            final = np.zeros(n, dtype=object)
            final_info = np.zeros(n, dtype=object)
            for i in np.flatnonzero(done):
                final[i] = {"state": states[i].copy(), "image": images[i].copy()}
                final_info[i] = {k: infos[k][i] for k in list(INFO_KEYS) + ["episode_metrics"]}
            self._finished += int(done.sum())
            seeds = self._next_seeds(done)
            s2, i2 = self._buffers()
            self._env.reset(done.astype(np.uint8).tolist(), seeds, [self._finished] * n, s2, i2)
            states[done], images[done] = s2[done], i2[done]
            key = "final_obs" if GYMNASIUM_1 else "final_observation"
            infos[key], infos["_" + key] = final, done.copy()
            infos["final_info"], infos["_final_info"] = final_info, done.copy()
        return {"state": states, "image": images}, rewards, terminated, truncated, infos

    def close_extras(self, **kwargs: Any) -> None:
        pass
