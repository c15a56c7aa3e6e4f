"""seaway: fuel-aware, safe ship navigation with reinforcement learning.

`import seaway` registers the Gymnasium environments `seaway/Case1-v0`, `seaway/Case2-v0`
and `seaway/Case3-v0` (with a vector entry point for `gymnasium.make_vec`); `seaway.make`
opens any scenario file. The environment itself is Rust (`crates/seaway-sim`), reached
through the extension `seaway._core`.
"""

from __future__ import annotations

from typing import Any

import gymnasium

from . import _core
from .envs import SeawayEnv
from .vector import VectorEnv

__version__ = _core.__version__
__all__ = ["SeawayEnv", "VectorEnv", "make", "make_vec", "CASES"]

#: The paper's three voyage cases, by Gymnasium id.
CASES = {"seaway/Case1-v0": "case1", "seaway/Case2-v0": "case2", "seaway/Case3-v0": "case3"}


def make(scenario: str, **kwargs: Any) -> SeawayEnv:
    """One environment of a scenario: `case1`, `case2`, `case3` or the path of a scenario TOML
    file (docs/guide.md, "Scenario files"). `fuel_model=` a trained model (`seaway fuel train`)."""
    return SeawayEnv(scenario=str(scenario), **kwargs)


def make_vec(scenario: str, num_envs: int, **kwargs: Any) -> VectorEnv:
    """`num_envs` copies of a scenario stepped in Rust threads (see `VectorEnv`)."""
    return VectorEnv(num_envs=num_envs, scenario=str(scenario), **kwargs)


def _register() -> None:
    for env_id, case in CASES.items():
        if env_id in gymnasium.registry:
            continue
        spec: dict[str, Any] = {
            "id": env_id,
            "entry_point": "seaway.envs:SeawayEnv",
            "kwargs": {"scenario": case},
        }
        try:
            gymnasium.register(**spec, vector_entry_point="seaway.vector:VectorEnv")
        except TypeError:  # Gymnasium without vector entry points
            gymnasium.register(**spec)


_register()
