#!/usr/bin/env bash
# seaway's GBDT against XGBoost (hist) on the same generated records and the same split, in the
# same run: R², fit time on all cores, and single-row prediction latency.
#
#   bench/fuel_xgboost.sh [--json] [VESSELS DAYS] [TREES DEPTH LEARNING_RATE BINS]
#
# Defaults: 300 vessels × 60 days (432,000 hourly rows), 300 trees of depth 8, learning rate
# 0.1, 256 bins, and the unseen-vessel split the figures in docs/benchmarks.md were measured on
# (SPLIT=vessel-day or SPLIT=later in the environment for the others). Sets up xgboost-cpu,
# numpy and pandas in bench/.venv on first use (PyPI).
set -euo pipefail
cd "$(dirname "$0")/.."
json=0
if [ "${1:-}" = "--json" ]; then json=1; shift; fi
vessels=${1:-300}; days=${2:-60}; trees=${3:-300}; depth=${4:-8}; lr=${5:-0.1}; bins=${6:-256}
threads=$(nproc)
if [ ! -x bench/.venv/bin/python ]; then python3 -m venv bench/.venv >&2; fi
bench/.venv/bin/python -c 'import xgboost, pandas' 2>/dev/null || bench/.venv/bin/pip install -q xgboost-cpu numpy pandas >&2
cargo build --release -q -p seaway >&2
dir=$(mktemp -d /tmp/seaway-fuel-bench.XXXXXX)
sw=./target/release/seaway
$sw fuel synth --vessels "$vessels" --days "$days" --seed 1 --out "$dir/records.csv" >&2
common=(--trees "$trees" --depth "$depth" --learning-rate "$lr" --bins "$bins" --early-stopping 0)
$sw fuel compare --data "$dir/records.csv" --models gbdt --no-tune --split "${SPLIT:-unseen}" "${common[@]}" --export-split "$dir/split" --json > "$dir/seaway.json"
$sw fuel train --data "$dir/records.csv" --model gbdt "${common[@]}" --out "$dir/gbdt.json" --json > /dev/null
$sw fuel bench --model "$dir/gbdt.json" --data "$dir/records.csv" --json > "$dir/seaway_bench.json"
bench/.venv/bin/python bench/fuel_xgboost.py "$dir/split/paper" "$trees" "$depth" "$lr" "$bins" "$threads" > "$dir/xgboost.json"
cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')
python3 - "$json" "$cpu" "$threads" "$dir" <<'PY'
import json, sys
as_json, cpu, threads, d = sys.argv[1] == "1", sys.argv[2], int(sys.argv[3]), sys.argv[4]
s = json.load(open(f"{d}/seaway.json"))["models"][0]
b = json.load(open(f"{d}/seaway_bench.json"))
x = json.load(open(f"{d}/xgboost.json"))
out = {"cpu": cpu, "threads": threads,
       "seaway": {"r2": s["r2"], "fit_s": s["fit_s"], "predict_s": s["predict_s"], "predict_one_us": b["predict_one_us"]},
       "xgboost": x}
if as_json:
    print(json.dumps(out, indent=2))
else:
    print(f"cpu        {cpu}, {threads} threads; {x['rows_train']} train rows, {x['rows_test']} test rows (split by vessel and time)")
    print(f"{'':10} {'R²':>8} {'fit (s)':>9} {'one row (µs)':>13}")
    print(f"{'seaway':10} {s['r2']:8.4f} {s['fit_s']:9.2f} {b['predict_one_us']:13.2f}")
    print(f"{'xgboost ' + x['xgboost']:10} {x['r2']:8.4f} {x['fit_s']:9.2f} {x['predict_one_us']:13.2f}")
    print(f"R² difference {s['r2'] - x['r2']:+.4f}; fit time ratio {s['fit_s'] / x['fit_s']:.2f}")
PY
echo "(files in $dir)" >&2
