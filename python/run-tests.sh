#!/usr/bin/env bash
# The Python package's tests, as CI runs them: the package built and installed with pip (maturin
# from PyPI as its build backend) into two virtual environments under target/, one with the
# newest Gymnasium 1.x and NumPy 2, one with Gymnasium 0.29.1 and NumPy 1 (what CleanRL and
# older Stable-Baselines3 releases pin); then the Ray path with the first. Needs the CLI built
# (`cargo test --workspace --release` or `cargo build --release`): the tests run it.
set -euo pipefail
cd "$(dirname "$0")/.."
py=${PYTHON:-python3}
# One wheel for both environments (abi3): built once, with maturin from PyPI.
rm -rf target/wheels
"$py" -m pip wheel -q --no-deps ./python -w target/wheels
wheel=$(ls target/wheels/seaway-*.whl)
declare -A specs=(
  [new]="gymnasium>=1,<2 numpy>=2"
  [old]="gymnasium==0.29.1 numpy<2"
)
for name in new old; do
  venv=target/pyenv-$name
  [ -x "$venv/bin/python" ] || "$py" -m venv "$venv"
  # shellcheck disable=SC2086
  "$venv/bin/pip" install -q ${specs[$name]} "pytest>=7"
  "$venv/bin/pip" install -q --force-reinstall --no-deps "$wheel"
  echo "== pytest with $("$venv/bin/python" -c 'import gymnasium, numpy; print("gymnasium", gymnasium.__version__, "numpy", numpy.__version__)')"
  "$venv/bin/python" -m pytest -q python/tests -p no:cacheprovider --rootdir python \
    --ignore python/tests/test_ray.py
done
# The Ray path: a two-node cluster on loopback, in a network namespace of its own (Ray binds the
# machine's own address even when told 127.0.0.1).
venv=target/pyenv-new
"$venv/bin/pip" install -q "ray>=2.40,<3"
echo "== pytest of the Ray path in a network namespace"
ns=""
for u in "unshare -n" "unshare -rn"; do
  if $u bash -c 'ip link set lo up' 2>/dev/null; then ns=$u; break; fi
done
if [ -z "$ns" ]; then
  echo "!! no network namespace here (unshare -n and unshare -rn refused): the Ray path is NOT tested" >&2
  exit 0
fi
$ns bash -c 'ip link set lo up && exec "$0" -m pytest -q python/tests/test_ray.py -p no:cacheprovider --rootdir python' \
  "$venv/bin/python"
