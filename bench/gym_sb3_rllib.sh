#!/usr/bin/env bash
# Stable-Baselines3 and RLlib on seaway's Gymnasium environments: SB3's own `check_env`, SB3 PPO
# on `seaway/Case1-v0` and on the vector environment (same-step autoreset under SB3's VecEnv
# API), and RLlib PPO on the new API stack with two env runners stepping `seaway.VectorEnv` for
# one training iteration (inside a network namespace of its own: Ray binds the machine's own
# address even when told 127.0.0.1).
#
#   bench/gym_sb3_rllib.sh [STEPS] [ENVS]
#
# Sets up torch, stable-baselines3 and ray[rllib] in bench/.venv-rl on first use (PyPI; torch's
# wheels are large: keep it out of CI), installs the package from ./python into it.
set -euo pipefail
cd "$(dirname "$0")/.."
steps=${1:-4096}; envs=${2:-8}
if [ ! -x bench/.venv-rl/bin/python ]; then python3 -m venv bench/.venv-rl >&2; fi
bench/.venv-rl/bin/python -c 'import torch, stable_baselines3, ray.rllib' 2>/dev/null \
  || bench/.venv-rl/bin/pip install -q torch stable-baselines3 gymnasium numpy "ray[rllib]>=2.40,<3" >&2
bench/.venv-rl/bin/pip install -q ./python >&2
bench/.venv-rl/bin/python bench/gym_sb3_rllib.py sb3 --steps "$steps" --envs "$envs"
unshare -n bash -c 'ip link set lo up && RAY_AUTH_MODE=disabled RAY_USAGE_STATS_ENABLED=0 exec "$0" bench/gym_sb3_rllib.py rllib --envs "$1"' \
  bench/.venv-rl/bin/python "$envs"
