#!/usr/bin/env bash
# The Python package's tests, as CI runs them: the package built and installed with pip (maturin
# from PyPI as its build backend) into two virtual environments under target/, one with the
# newest Gymnasium 1.x and NumPy 2, one with Gymnasium 0.29.1 and NumPy 1 (what CleanRL and
# older Stable-Baselines3 releases pin). Needs the CLI built (`cargo test --workspace --release`
# or `cargo build --release`): the tests replay episodes through it.
set -euo pipefail
cd "$(dirname "$0")/.."
py=${PYTHON:-python3}
for spec in "gymnasium>=1,<2 numpy>=2" "gymnasium==0.29.1 numpy<2"; do
  name=$(echo "$spec" | tr -c 'a-z0-9\n' '_' | cut -c1-40)
  venv=target/pyenv-$name
  [ -x "$venv/bin/python" ] || "$py" -m venv "$venv"
  # shellcheck disable=SC2086
  "$venv/bin/pip" install -q $spec "pytest>=7"
  "$venv/bin/pip" install -q ./python
  echo "== pytest with $("$venv/bin/python" -c 'import gymnasium, numpy; print("gymnasium", gymnasium.__version__, "numpy", numpy.__version__)')"
  "$venv/bin/python" -m pytest -q python/tests -p no:cacheprovider --rootdir python
done
