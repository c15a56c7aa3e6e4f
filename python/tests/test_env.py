"""The Python environment against the Rust one, Gymnasium's checker and its rules."""

import csv
import json
import subprocess
import zlib

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import seaway
from seaway.vector import GYMNASIUM_1


@pytest.mark.parametrize("env_id", sorted(seaway.CASES))
def test_gymnasiums_checker_passes_on_every_registered_environment(env_id):
    env = gymnasium.make(env_id, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    obs, _ = env.reset(seed=1)
    assert obs["state"].dtype == np.float32 and obs["state"].shape == (9,)
    assert obs["image"].dtype == np.float32 and obs["image"].shape == (3, 64, 64)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3


def image_crc(image: np.ndarray) -> int:
    return zlib.crc32(np.ascontiguousarray(image, dtype="<f4").tobytes())


def test_a_whole_episode_is_bit_identical_to_the_rust_environment(tmp_path, seaway_bin):
    rng = np.random.default_rng(7)
    env = seaway.make("case1")
    # A steady course with noise: long enough to meet traffic and end the episode.
    actions = np.stack(
        [rng.normal(0.0, 4.0, 400), rng.uniform(8.0, 14.0, 400)], axis=1
    ).astype(np.float32)
    path = tmp_path / "actions.csv"
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["dpsi_deg", "stw_kn"])
        for a in actions:
            w.writerow([repr(float(a[0])), repr(float(a[1]))])
    out = subprocess.run(
        [seaway_bin, "env", "replay", "--scenario", "case1", "--seed", "11", "--episode", "0",
         "--actions", path],
        check=True, capture_output=True, text=True,
    ).stdout.splitlines()
    rust = [json.loads(l) for l in out]
    metrics = rust.pop()["metrics"]

    obs, info = env.reset(seed=11, options={"episode": 0})
    ours = [(obs, 0.0, False, False)]
    for a in actions:
        obs, r, te, tr, info = env.step(a)
        ours.append((obs, r, te, tr))
        if te or tr:
            break
    assert len(ours) == len(rust), "the same number of steps"
    assert ours[-1][2] or ours[-1][3], "the episode ended"
    for k, ((o, r, te, tr), want) in enumerate(zip(ours, rust)):
        assert np.array_equal(o["state"], np.asarray(want["state"], dtype=np.float32)), k
        assert image_crc(o["image"]) == want["image_crc32"], k
        assert r == want["reward"] and te == want["terminated"] and tr == want["truncated"], k
    assert info["episode_metrics"] == metrics
    assert info["fuel_t"] == metrics["afc"] and info["outcome"] == metrics["outcome"]


def run_single(seed, episode, actions):
    env = seaway.make("case1")
    obs, _ = env.reset(seed=seed, options={"episode": episode})
    steps = [(obs["state"].copy(), 0.0, False, False)]
    for a in actions:
        obs, r, te, tr, _ = env.step(a)
        steps.append((obs["state"].copy(), r, te, tr))
        if te or tr:
            break
    return steps


def vector_actions(n, horizon, turning):
    """Noisy actions for `n` copies, copy `turning` turning hard all the way (it ends early,
    aground or out of the region), and each copy's episode sailed alone with them."""
    rng = np.random.default_rng(3)
    acts = np.stack([rng.normal(0, 3, (horizon, n)), rng.uniform(9, 14, (horizon, n))], axis=2)
    acts[:, turning, 0] = 30.0
    acts = acts.astype(np.float32)
    return acts, [run_single(20 + i, 0, acts[:, i]) for i in range(n)]


@pytest.mark.skipif(not GYMNASIUM_1, reason="next-step autoreset is Gymnasium 1.x's")
def test_the_vector_environment_resets_a_finished_copy_on_its_next_step():
    n, horizon = 3, 420
    v = gymnasium.make_vec("seaway/Case1-v0", num_envs=n)
    assert isinstance(v, seaway.VectorEnv)
    assert v.metadata["autoreset_mode"].name == "NEXT_STEP"
    acts, singles = vector_actions(n, horizon, turning=2)
    obs, _ = v.reset(seed=20)
    checked = 0
    for t in range(horizon):
        finished_before = v._finished
        obs, r, te, tr, infos = v.step(acts[t])
        for i in range(n):
            s = singles[i]
            if t + 1 < len(s):
                # Still the first episode: step for step the single environment's.
                st, rr, tte, ttr = s[t + 1]
                assert np.array_equal(obs["state"][i], st) and r[i] == rr, (t, i)
                assert te[i] == tte and tr[i] == ttr, (t, i)
                if tte or ttr:
                    assert infos["_episode_metrics"][i]
                    assert infos["outcome"][i] == infos["episode_metrics"][i]["outcome"]
            elif t + 1 == len(s):
                # The step after the end: a reset, reward 0, neither flag, action ignored.
                assert r[i] == 0.0 and not te[i] and not tr[i], (t, i)
                seed = v._seeds[i]
                fresh = seaway.make("case1")
                # Its curriculum index: the episodes finished before this step.
                want, _ = fresh.reset(seed=seed, options={"episode": finished_before})
                assert np.array_equal(obs["state"][i], want["state"]), (t, i)
                checked += 1
    assert checked >= 1, "a copy finished and was reset"


def test_bad_input_raises_with_the_rust_message_and_the_env_survives(tmp_path):
    env = seaway.make("case1")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3, dtype=np.float32))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 10.0], dtype=np.float32))
    with pytest.raises(ValueError, match="no-such-scenario"):
        seaway.make("no-such-scenario")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 'x'\n[own_ship]\nstw_max_kn = 'fast'\n")
    with pytest.raises(ValueError, match="bad.toml"):
        seaway.make(str(bad))
    v = seaway.make_vec("case1", 2)
    v.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        v.step(np.zeros((3, 2), dtype=np.float32))
    with pytest.raises(ValueError, match="finite"):
        v.step(np.array([[0, 10], [np.inf, 10]], dtype=np.float32))
    # Still usable after every refusal.
    _, r, _, _, _ = env.step(np.array([0.0, 10.0], dtype=np.float32))
    assert np.isfinite(r)


def test_seeding_follows_gymnasium():
    env = seaway.make("case1")
    a, _ = env.reset(seed=5)
    b, _ = env.reset(seed=5)
    assert np.array_equal(a["image"], b["image"]) and np.array_equal(a["state"], b["state"])
    env.reset(seed=9)
    _, i1 = env.reset()
    env.reset(seed=9)
    _, i2 = env.reset()
    assert i1["traffic_seed"] == i2["traffic_seed"], "unseeded resets follow the last seed"


def test_the_vector_environment_resets_a_finished_copy_in_the_same_step_when_asked():
    # Gymnasium 0.29's only mode; on 1.x `autoreset_mode="same_step"` (SB3's way).
    n, horizon = 2, 420
    if GYMNASIUM_1:
        v = seaway.VectorEnv(num_envs=n, autoreset_mode="same_step")
        assert v.metadata["autoreset_mode"].name == "SAME_STEP"
        key = "final_obs"
    else:
        v = seaway.VectorEnv(num_envs=n)
        key = "final_observation"
    acts, singles = vector_actions(n, horizon, turning=1)
    v.reset(seed=20)
    checked = 0
    for t in range(horizon):
        finished_before = v._finished
        obs, r, te, tr, infos = v.step(acts[t])
        for i in range(n):
            s = singles[i]
            if t + 1 < len(s):
                st, rr, tte, ttr = s[t + 1]
                assert r[i] == rr and te[i] == tte and tr[i] == ttr, (t, i)
                if tte or ttr:
                    # The last observation is in the infos; the returned one is the reset's.
                    assert infos["_" + key][i]
                    assert np.array_equal(infos[key][i]["state"], st)
                    assert infos["final_info"][i]["outcome"] == infos["outcome"][i]
                    fresh = seaway.make("case1")
                    # Its curriculum index: the episodes finished, this step's included.
                    episode = finished_before + int((te | tr).sum())
                    want, _ = fresh.reset(seed=v._seeds[i], options={"episode": episode})
                    assert np.array_equal(obs["state"][i], want["state"]), (t, i)
                    checked += 1
                else:
                    assert np.array_equal(obs["state"][i], st), (t, i)
    assert checked >= 1
