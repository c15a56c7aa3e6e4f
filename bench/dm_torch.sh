#!/usr/bin/env bash
# The traffic diffusion model's denoiser in seaway (burn) and in PyTorch, same layers, same
# batch, same threads, in the same run: training steps/s and DDIM generation time.
#
#   bench/dm_torch.sh [--json] [LEN BATCH STEPS N DDIM_STEPS]
#
# Defaults: T = 64, batch 128, 30 timed steps, 1,000 tracks by DDIM-50. Uses bench/.venv-rl
# (set up by bench/ppo_sb3.sh, or here on first use: torch from PyPI is large).
set -euo pipefail
cd "$(dirname "$0")/.."
json=0
if [ "${1:-}" = "--json" ]; then json=1; shift; fi
len=${1:-64}; b=${2:-128}; s=${3:-30}; n=${4:-1000}; k=${5:-50}
threads=$(nproc)
if [ ! -x bench/.venv-rl/bin/python ]; then python3 -m venv bench/.venv-rl >&2; fi
bench/.venv-rl/bin/python -c 'import torch' 2>/dev/null || bench/.venv-rl/bin/pip install -q torch numpy >&2
cargo build --release -q -p seaway >&2
sw=$(./target/release/seaway bench dm --len "$len" --batch-size "$b" --steps "$s" --n "$n" --ddim-steps "$k" --json)
py=$(bench/.venv-rl/bin/python bench/dm_torch.py "$len" "$b" "$s" "$n" "$k" "$threads")
python3 - "$json" "$sw" "$py" <<'PY'
import json, sys
as_json, sw, py = sys.argv[1] == "1", json.loads(sys.argv[2]), json.loads(sys.argv[3])
res = {"seaway": sw, "torch": py, "train_vs_torch": sw["train_steps_per_s"] / py["train_steps_per_s"],
       "sample_vs_torch": py["sample_s"] / sw["sample_s"]}
if as_json:
    print(json.dumps(res, indent=2))
else:
    print(f"denoiser   T = {sw['len']}, batch {sw['batch_size']}, {py['threads']} threads, torch {py['torch']}")
    print(f"{'':20}{'train steps/s':>15}{'DDIM-' + str(sw['sample_ddim_steps']) + ' x ' + str(sw['sample_n']) + ' (s)':>22}")
    print(f"{'seaway (burn flex)':20}{sw['train_steps_per_s']:15.2f}{sw['sample_s']:22.2f}")
    print(f"{'PyTorch':20}{py['train_steps_per_s']:15.2f}{py['sample_s']:22.2f}")
    print(f"training {res['train_vs_torch']:.2f}x PyTorch; generation {res['sample_vs_torch']:.2f}x PyTorch's speed")
PY
