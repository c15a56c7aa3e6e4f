"""The experiment's training runs on a two-node Ray cluster started on loopback by the test:
the report's metrics equal the local pipeline's, and losing a node mid-run still finishes.

Ray binds the machine's own address even when told 127.0.0.1, so this runs only inside a
network namespace of its own where loopback is the only interface (`python/run-tests.sh`
runs it under `unshare -n`)."""

import json
import os
import pathlib
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

import pytest

# A cluster of this test's own, on loopback only: no token (read when Ray is imported).
os.environ["RAY_AUTH_MODE"] = "disabled"
os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
ray = pytest.importorskip("ray")

# The interfaces of this process's network namespace (/sys/class/net shows the mounter's).
ONLY_LOOPBACK = [name for _, name in socket.if_nameindex()] == ["lo"]
pytestmark = pytest.mark.skipif(
    not ONLY_LOOPBACK, reason="needs a network namespace with loopback only (unshare -n)"
)

PLAN = """
title = "ray"
seed = 3
[fuel]
vessels = 12
days = 12
models = ["gbdt"]
tune = false
trees = 20
scatter_points = 100
[traffic]
hours = 6
vessels = 40
len = 16
steps = 10
samples = 12
sampler_steps = 4
[agents]
methods = ["crl", "ddpg"]
cases = ["case1"]
episodes = 3
seeds = [0, 1]
eval_seeds = 1
envs = 2
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def results(path: pathlib.Path) -> dict:
    m = json.loads((path / "metrics.json").read_text())
    m.pop("meta")  # wall times, the machine: not results
    return untimed(m)


def untimed(v):
    """`v` without the rows' `training_wall_s` (each run's training time: measured)."""
    if isinstance(v, dict):
        return {k: untimed(x) for k, x in v.items() if k != "training_wall_s"}
    return v


def test_the_plan_on_a_two_node_ray_cluster_equals_the_local_pipeline(tmp_path, seaway_bin):
    env = dict(os.environ)
    plan = tmp_path / "plan.toml"
    plan.write_text(PLAN)
    local = tmp_path / "local"
    subprocess.run(
        [seaway_bin, "experiment", "--config", plan, "--out", local, "--jobs", "1"],
        check=True, capture_output=True, env=env,
    )
    # The driver reruns the stages before training where it is: let it reuse the local ones.
    out = tmp_path / "ray"
    out.mkdir()
    for d in ("fuel", "traffic"):
        shutil.copytree(local / d, out / d)

    exe_ray = pathlib.Path(sys.executable).with_name("ray")
    port = free_port()
    # Ray's socket paths must stay under the 107 bytes of a Unix socket's name.
    short = pathlib.Path(tempfile.mkdtemp(prefix="swray", dir="/tmp"))
    common = ["--node-ip-address", "127.0.0.1", "--num-cpus", "1", "--object-store-memory",
              "100000000", "--disable-usage-stats", "--block"]
    nodes = []
    try:
        nodes.append(subprocess.Popen(
            [exe_ray, "start", "--head", "--port", str(port), "--include-dashboard", "false",
             "--temp-dir", str(short / "h")] + common,
            env=env, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        ))
        time.sleep(8)
        assert nodes[0].poll() is None, "the head node did not start"
        nodes.append(subprocess.Popen(
            [exe_ray, "start", "--address", f"127.0.0.1:{port}", "--temp-dir", str(short / "w")]
            + common,
            env=env, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        ))
        deadline = time.time() + 60
        ray.init(address=f"127.0.0.1:{port}", log_to_driver=False)
        assert nodes[1].poll() is None, "the second node did not start"
        while len([n for n in ray.nodes() if n["Alive"]]) < 2:
            assert time.time() < deadline, "the second node never joined"
            time.sleep(1)
        ray.shutdown()

        driver = subprocess.Popen(
            [sys.executable, "-m", "seaway.experiment", "--config", plan, "--out", out,
             "--ray", f"127.0.0.1:{port}", "--seaway-bin", seaway_bin, "--retries", "3"],
            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )
        # Lose the worker node once the first run is back: the others are in flight.
        killed_with = None
        for line in driver.stderr:
            if "trained (1/" in line:
                killed_with = len(list((out / "runs" / "case1").glob("*-s*/")))
                os.killpg(nodes[1].pid, signal.SIGKILL)
                break
        rest = driver.stderr.read()
        assert driver.wait(timeout=900) == 0, rest
        assert killed_with is not None and killed_with < 4, "the node was lost mid-plan"
    finally:
        for n in nodes:
            try:
                os.killpg(n.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        shutil.rmtree(short, ignore_errors=True)
    assert "trained (4/4)" in rest
    assert results(out) == results(local)
