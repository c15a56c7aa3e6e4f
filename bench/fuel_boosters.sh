#!/usr/bin/env bash
# Depth-wise against leaf-wise boosting on one records file, each in seaway and in its reference
# library (XGBoost, LightGBM), on the same split: is Table 1's order the implementations' or the
# data's?
#
#   bench/fuel_boosters.sh [--json] RECORDS.csv [TREES DEPTH LEAVES LEARNING_RATE BINS EARLY_STOPPING]
#
# Defaults: 300 rounds, depth 10, 1,023 leaves (the top settings of `fuel compare`'s grids),
# learning rate 0.1, 256 bins, early stopping after 20 rounds, the first `vessel-day` split
# (SPLIT=later or SPLIT=unseen in the environment for the others). Sets up xgboost-cpu, lightgbm,
# numpy and pandas in bench/.venv on first use (PyPI).
set -euo pipefail
cd "$(dirname "$0")/.."
json=0
if [ "${1:-}" = "--json" ]; then json=1; shift; fi
records=${1:?usage: bench/fuel_boosters.sh [--json] RECORDS.csv [TREES DEPTH LEAVES LEARNING_RATE BINS EARLY_STOPPING]}
trees=${2:-300}; depth=${3:-10}; leaves=${4:-1023}; lr=${5:-0.1}; bins=${6:-256}; early=${7:-20}
threads=$(nproc)
if [ ! -x bench/.venv/bin/python ]; then python3 -m venv bench/.venv >&2; fi
bench/.venv/bin/python -c 'import xgboost, lightgbm, pandas' 2>/dev/null ||
  bench/.venv/bin/pip install -q xgboost-cpu lightgbm numpy pandas >&2
cargo build --release -q -p seaway >&2
dir=$(mktemp -d /tmp/seaway-boosters.XXXXXX)
./target/release/seaway fuel compare --data "$records" --models gbdt,lgbm --no-tune \
  --split "${SPLIT:-vessel-day}" --trees "$trees" --depth "$depth" --leaves "$leaves" \
  --learning-rate "$lr" --bins "$bins" --early-stopping "$early" \
  --export-split "$dir/split" --json > "$dir/seaway.json"
bench/.venv/bin/python bench/fuel_boosters.py "$dir/split/paper" "$trees" "$depth" "$leaves" "$lr" "$bins" "$early" "$threads" > "$dir/reference.json"
cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')
python3 - "$json" "$cpu" "$dir" <<'PY'
import json, sys
as_json, cpu, d = sys.argv[1] == "1", sys.argv[2], sys.argv[3]
s = {m["name"]: m for m in json.load(open(f"{d}/seaway.json"))["models"]}
r = json.load(open(f"{d}/reference.json"))
rows = [("seaway gbdt", s["gbdt"]), (f"xgboost {r['xgboost']['version']}", r["xgboost"]),
        ("seaway lgbm", s["lgbm"]), (f"lightgbm {r['lightgbm']['version']}", r["lightgbm"])]
if as_json:
    print(json.dumps({"cpu": cpu, "threads": r["threads"], "rows_train": r["rows_train"],
                      "rows_test": r["rows_test"], "seaway": s, "reference": r}, indent=2))
else:
    print(f"cpu {cpu}, {r['threads']} threads; {r['rows_train']} train rows, {r['rows_test']} test rows")
    print(f"{'':16} {'R²':>8} {'MAE':>8} {'RMSE':>8} {'fit (s)':>9}")
    for name, m in rows:
        print(f"{name:16} {m['r2']:8.4f} {m['mae']:8.4f} {m['rmse']:8.4f} {m['fit_s']:9.2f}")
    print(f"leaf-wise minus depth-wise R²: seaway {s['lgbm']['r2'] - s['gbdt']['r2']:+.4f}, "
          f"references {r['lightgbm']['r2'] - r['xgboost']['r2']:+.4f}")
PY
echo "(files in $dir)" >&2
