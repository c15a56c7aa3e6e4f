"""`python -m seaway.experiment`: seaway's experiment plan, its training runs spread over a Ray
cluster.

    python -m seaway.experiment --config experiments/paper.toml --out results/ --ray auto

The driver runs the stages before training where it is (`seaway experiment --list-runs`:
fuel models and the traffic diffusion model, reusing what is finished), submits every
unfinished training run of the plan as a Ray task (each on whichever node has free cores; the
stages' outputs travel with it through Ray's object store), writes each returned run folder
where the local pipeline would, and then assembles the report exactly as the local pipeline
does (`seaway experiment`, which reuses the finished runs and judges them). A task that fails,
or whose node is lost, is retried (`--retries`); a rerun reuses finished runs as
`seaway experiment` does. Without `--ray` it is `seaway experiment` itself.

Every node needs the seaway binary: the driver's (`--seaway-bin`, `SEAWAY_BIN`, or `seaway` on
`PATH`) is looked for at the same path on the nodes; `--node-seaway-bin` names another.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import pathlib
import shutil
import subprocess
import sys
import tarfile
import tempfile
from typing import Any

#: The stages' outputs a training run reads (besides the plan's resolved `config.json`).
STAGE_FILES = ("config.json", "fuel/gbdt.json", "traffic/generated.parquet")


def find_seaway(explicit: str | None) -> str:
    """The seaway binary: `explicit`, `SEAWAY_BIN`, or `seaway` on `PATH`."""
    for c in (explicit, os.environ.get("SEAWAY_BIN"), shutil.which("seaway")):
        if c and pathlib.Path(c).is_file():
            return str(pathlib.Path(c).resolve())
    raise SystemExit(
        "error: cannot find the seaway binary: build it (`cargo build --release`) and pass "
        "--seaway-bin target/release/seaway, set SEAWAY_BIN, or put `seaway` on PATH"
    )


def tar_bytes(root: pathlib.Path, members: list[str]) -> bytes:
    """`members` (paths under `root`; missing ones skipped) as a gzipped tar."""
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as t:
        for m in members:
            p = root / m
            if p.exists():
                t.add(p, arcname=m)
    return buf.getvalue()


def untar(data: bytes, into: pathlib.Path) -> None:
    with tarfile.open(fileobj=io.BytesIO(data), mode="r:gz") as t:
        # Only what this module packed: relative paths, no links out of `into`.
        for m in t.getmembers():
            if m.name.startswith("/") or ".." in pathlib.PurePath(m.name).parts or m.issym() or m.islnk():
                raise ValueError(f"refusing archive member {m.name!r}")
        t.extractall(into)


def train_run(exe: str, stage: bytes, key: str, run_dir: str, partial: bytes | None, threads: int) -> bytes:
    """One training run in a temporary results folder holding the stages' outputs (and the
    run's own checkpoint, when it resumes); returns the run folder as a gzipped tar."""
    with tempfile.TemporaryDirectory(prefix="seaway-run-") as tmp:
        out = pathlib.Path(tmp)
        untar(stage, out)
        if partial:
            untar(partial, out)
        env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
        p = subprocess.run(
            [exe, "experiment", "--config", str(out / "config.json"), "--out", str(out), "--worker", key],
            env=env, stdin=subprocess.DEVNULL, capture_output=True, text=True,
        )
        if p.returncode != 0:
            raise RuntimeError(f"training run {key} failed ({p.returncode}):\n{p.stderr[-4000:]}")
        return tar_bytes(out, [run_dir])


def install_run(out: pathlib.Path, run_dir: str, data: bytes) -> None:
    """Writes a returned run folder at `out/run_dir`, whole or not at all (unpacked beside it,
    then renamed over the old one)."""
    target = out / run_dir
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".incoming-", dir=target.parent) as tmp:
        untar(data, pathlib.Path(tmp))
        got = pathlib.Path(tmp) / run_dir
        if not got.is_dir():
            raise RuntimeError(f"the task for {run_dir} returned no run folder")
        old = target.with_name(target.name + ".old")
        if target.exists():
            target.rename(old)
        got.rename(target)
        if old.exists():
            shutil.rmtree(old)


def run_on_ray(args: argparse.Namespace, exe: str) -> None:
    import ray

    out = pathlib.Path(args.out).resolve()
    listed = subprocess.run(
        [exe, "experiment", "--config", args.config, "--out", str(out), "--list-runs"],
        check=True, stdout=subprocess.PIPE, text=True,
    ).stdout
    runs = [r for r in json.loads(listed) if not r["finished"]]
    print(f"seaway.experiment: {len(runs)} training runs to train on Ray", file=sys.stderr)
    if runs:
        ray.init(address=args.ray, log_to_driver=False)
        node_exe = args.node_seaway_bin or exe
        stage = ray.put(tar_bytes(out, list(STAGE_FILES)))
        task = ray.remote(num_cpus=args.cpus_per_run, max_retries=args.retries, retry_exceptions=True)(
            train_run
        )
        pending: dict[Any, dict[str, Any]] = {}
        for r in runs:
            partial = tar_bytes(out, [r["dir"]]) if (out / r["dir"]).exists() else None
            ref = task.remote(node_exe, stage, r["key"], r["dir"], partial, args.cpus_per_run)
            pending[ref] = r
        done = 0
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            r = pending.pop(ready[0])
            install_run(out, r["dir"], ray.get(ready[0]))
            done += 1
            print(f"seaway.experiment: {r['key']} trained ({done}/{len(runs)})", file=sys.stderr)
        ray.shutdown()
    # The report, exactly as the local pipeline writes it (every run now reused).
    subprocess.run(
        [exe, "experiment", "--config", args.config, "--out", str(out), "--jobs", "1"], check=True
    )


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m seaway.experiment", description=__doc__.splitlines()[0])
    p.add_argument("--config", required=True, help="the experiment plan (TOML)")
    p.add_argument("--out", default="results", help="the results folder")
    p.add_argument("--ray", metavar="ADDRESS", help="a Ray cluster (`auto`, or host:port); without it, the local pipeline")
    p.add_argument("--jobs", type=int, default=0, help="without --ray: training runs at a time")
    p.add_argument("--retries", type=int, default=3, help="retries of a failed or lost task")
    p.add_argument("--cpus-per-run", type=int, default=1, help="cores a training run reserves")
    p.add_argument("--seaway-bin", help="the seaway binary (default: SEAWAY_BIN, or seaway on PATH)")
    p.add_argument("--node-seaway-bin", help="the seaway binary's path on the nodes (default: the driver's)")
    args = p.parse_args(argv)
    exe = find_seaway(args.seaway_bin)
    if args.ray:
        run_on_ray(args, exe)
    else:
        subprocess.run(
            [exe, "experiment", "--config", args.config, "--out", args.out, "--jobs", str(args.jobs)],
            check=True,
        )


if __name__ == "__main__":
    main()
