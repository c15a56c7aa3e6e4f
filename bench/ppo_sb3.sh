#!/usr/bin/env bash
# PPO throughput side by side: seaway (burn) against Stable-Baselines3 PPO and a plain PyTorch
# update loop, the same network and settings, the same number of threads, in the same run.
#
#   bench/ppo_sb3.sh [--json] [--envs N] [N_STEPS BATCH_SIZE EPOCHS ROLLOUTS]
#
# N environment copies on both sides (default 1): seaway `--envs N`, SB3 a `DummyVecEnv` of N.
# N_STEPS is per copy, as both count it (default 2048/N, so a rollout holds 2,048 samples at
# any N); batch 256, 10 epochs, 1 rollout. Sets up torch, stable-baselines3 and
# gymnasium in bench/.venv-rl on first use (PyPI; torch's wheels are large, keep it out of CI).
set -euo pipefail
cd "$(dirname "$0")/.."
json=0
if [ "${1:-}" = "--json" ]; then json=1; shift; fi
envs=1
if [ "${1:-}" = "--envs" ]; then envs=${2:?--envs needs a number}; shift 2; fi
n=${1:-$((2048 / envs))}; b=${2:-256}; e=${3:-10}; r=${4:-1}
threads=$(nproc)
if [ ! -x bench/.venv-rl/bin/python ]; then python3 -m venv bench/.venv-rl >&2; fi
bench/.venv-rl/bin/python -c 'import torch, stable_baselines3' 2>/dev/null \
  || bench/.venv-rl/bin/pip install -q torch stable-baselines3 gymnasium numpy >&2
cargo build --release -q -p seaway >&2
sw=$(./target/release/seaway bench ppo --envs "$envs" --n-steps "$n" --batch-size "$b" --epochs "$e" --rollouts "$r" --json)
py=$(bench/.venv-rl/bin/python bench/ppo_sb3.py "$n" "$b" "$e" "$threads" "$r" "$envs")
machine=$(lscpu | sed -n 's/^Model name: *//p' | head -1)
python3 - "$json" "$sw" "$py" "$machine" <<'PY'
import json, sys
as_json, sw, py = sys.argv[1] == "1", json.loads(sys.argv[2]), json.loads(sys.argv[3])
res = {"machine": sys.argv[4], "seaway": sw, "python": py,
       "end_to_end_vs_sb3": sw["env_steps_per_s"] / py["sb3"]["env_steps_per_s"],
       "update_vs_plain_torch": sw["update_samples_per_s"] / py["plain_torch"]["update_samples_per_s"]}
if as_json:
    print(json.dumps(res, indent=2))
else:
    print(f"machine    {res['machine']}")
    print(f"settings   {sw['envs']} env x {sw['n_steps']} steps, batch {sw['batch_size']}, {sw['epochs']} epochs, {py['threads']} threads, torch {py['torch']}")
    print(f"{'':22}{'env steps/s':>12}{'update samples/s':>18}")
    print(f"{'seaway (burn flex)':22}{sw['env_steps_per_s']:12.1f}{sw['update_samples_per_s']:18.0f}")
    print(f"{'SB3 PPO':22}{py['sb3']['env_steps_per_s']:12.1f}{py['sb3']['update_samples_per_s']:18.0f}")
    print(f"{'plain PyTorch update':22}{'':>12}{py['plain_torch']['update_samples_per_s']:18.0f}")
    print(f"end to end vs SB3 {res['end_to_end_vs_sb3']:.2f}x; update vs plain PyTorch {res['update_vs_plain_torch']:.2f}x")
PY
