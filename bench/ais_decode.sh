#!/usr/bin/env bash
# Decoding speed, seaway against pyais, on the same file in the same run, each on one core.
#
#   bench/ais_decode.sh [--json] [FILE] [SECONDS]
#
# FILE defaults to data/ais/dma_stream_2010-06-11.nmea (DMA, with fragments and
# $PGHP time tags). Sets up pyais in bench/.venv on first use (PyPI), builds seaway in release.
set -euo pipefail
cd "$(dirname "$0")/.."
json=0
if [ "${1:-}" = "--json" ]; then json=1; shift; fi
file=${1:-data/ais/dma_stream_2010-06-11.nmea}
secs=${2:-3}
if [ ! -x bench/.venv/bin/python ]; then
  python3 -m venv bench/.venv >&2
  bench/.venv/bin/pip install -q 'pyais==3.3.1' >&2
fi
cargo build --release -q -p seaway >&2
pin=""
command -v taskset >/dev/null && pin="taskset -c 0"
seaway=$($pin ./target/release/seaway ais bench "$file" --seconds "$secs" --json)
pyais=$($pin bench/.venv/bin/python bench/pyais_decode.py "$file" "$secs")
cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')
python3 - "$json" "$file" "$cpu" "$seaway" "$pyais" <<'PY'
import json, sys
as_json, path, cpu = sys.argv[1] == "1", sys.argv[2], sys.argv[3]
s, p = json.loads(sys.argv[4]), json.loads(sys.argv[5])
ratio = s["sentences_per_s"] / p["sentences_per_s"]
out = {"file": path, "cpu": cpu, "threads": 1, "seaway": s, "pyais": p, "speedup": ratio}
if as_json:
    print(json.dumps(out, indent=2))
else:
    print(f"file      {path} ({s['sentences']} sentences, {s['messages']} messages a pass)")
    print(f"cpu       {cpu}, one core each")
    print(f"seaway    {s['sentences_per_s']:>12,.0f} sentences/s  {s['messages_per_s']:>12,.0f} messages/s")
    print(f"{p['decoder']:<9} {p['sentences_per_s']:>12,.0f} sentences/s  {p['messages_per_s']:>12,.0f} messages/s")
    print(f"speedup   {ratio:.1f}x")
PY
