#!/usr/bin/env python3
"""Steps per second through Python with a random policy, one copy (`seaway.make`) and N
copies (`seaway.VectorEnv`, with `copy=False` as the native bench reuses its buffers, and with
Gymnasium's default `copy=True`), beside the Rust-native `seaway env bench` in the same run.

    python bench/python_env.py [--envs 64] [--steps 200] [--single-steps 5000] [--json]

Needs the package installed (`pip install ./python`) and the CLI built
(`cargo build --release`; `SEAWAY_BIN` overrides its path).
"""

import argparse
import json
import os
import pathlib
import platform
import subprocess
import time

import numpy as np

import seaway

ROOT = pathlib.Path(__file__).resolve().parents[1]


def cpu_name() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def random_actions(space, n, rng):
    lo, hi = space.low, space.high
    return (lo + rng.random((n,) + lo.shape) * (hi - lo)).astype(np.float32)


def single(scenario: str, steps: int) -> float:
    env = seaway.make(scenario)
    env.prewarm()  # as the native bench builds its traffic before it times
    rng = np.random.default_rng(0)
    acts = random_actions(env.action_space, steps, rng)
    env.reset(seed=0)
    t0 = time.perf_counter()
    for a in acts:
        _, _, te, tr, _ = env.step(a)
        if te or tr:
            env.reset()
    return steps / (time.perf_counter() - t0)


def vector(scenario: str, n: int, steps: int, copy: bool) -> float:
    v = seaway.make_vec(scenario, n, copy=copy)
    rng = np.random.default_rng(0)
    acts = random_actions(v.single_action_space, steps * n, rng).reshape(steps, n, 2)
    v.reset(seed=0)
    t0 = time.perf_counter()
    for a in acts:
        v.step(a)
    return steps * n / (time.perf_counter() - t0)


def native(scenario: str, n: int, steps: int) -> float:
    exe = os.environ.get("SEAWAY_BIN", str(ROOT / "target" / "release" / "seaway"))
    out = subprocess.run(
        [exe, "env", "bench", "--scenario", scenario, "--envs", str(n), "--steps", str(steps), "--json"],
        check=True, capture_output=True, text=True,
    ).stdout
    d = json.loads(out)
    return float(d["steps_per_s"])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="case1")
    p.add_argument("--envs", type=int, default=64)
    p.add_argument("--steps", type=int, default=200, help="steps of each copy (vector and native)")
    p.add_argument("--single-steps", type=int, default=5000)
    p.add_argument("--json", action="store_true")
    a = p.parse_args()
    r = {
        "machine": f"{cpu_name()} ({os.cpu_count()} logical cores)",
        "scenario": a.scenario,
        "envs": a.envs,
        "native_steps_per_s": native(a.scenario, a.envs, a.steps),
        "python_vector_steps_per_s": vector(a.scenario, a.envs, a.steps, copy=False),
        "python_vector_copy_steps_per_s": vector(a.scenario, a.envs, a.steps, copy=True),
        "python_single_steps_per_s": single(a.scenario, a.single_steps),
    }
    r["vector_fraction_of_native"] = r["python_vector_steps_per_s"] / r["native_steps_per_s"]
    if a.json:
        print(json.dumps(r, indent=2))
    else:
        for k, v in r.items():
            print(f"{k}: {v:,.3f}" if isinstance(v, float) else f"{k}: {v}")


if __name__ == "__main__":
    main()
