#!/usr/bin/env bash
# The full plan (experiments/paper.toml) took 1 h 31 min of a 2-core machine from an empty folder
# (docs/benchmarks.md, "The full plan"; 6.5 h when the record was made), most of a sitting on a
# machine that does not keep its files. Its progress is kept in the repository as
# a weight-free record (`seaway experiment --pack`), experiments/paper-run/, a few megabytes.
#
#   experiments/paper-run.sh run  [WORK]   carry the record into WORK/results (default
#                                          /tmp/paper-run) and run the plan there, two
#                                          training runs at a time; stop it at any moment
#   experiments/paper-run.sh pack [WORK]   write what WORK/results has finished back into
#                                          experiments/paper-run/ (commit it)
#
# The record holds each stage's results and every finished run's config, episodes, evaluation
# and checkpoint state; the fuel stage fits the environment's GBDT again from the seed (a few
# minutes), and the runs' stamps hold it to the bytes they trained with.
set -euo pipefail
cd "$(dirname "$0")/.."
cmd=${1:?usage: experiments/paper-run.sh run|pack [WORK]}
work=${2:-/tmp/paper-run}
record=experiments/paper-run
cargo build --release --quiet
seaway=target/release/seaway
case "$cmd" in
  run)
    mkdir -p "$work/results"
    if [ -d "$record" ]; then
      # Never over what the work folder already has (it may be further on).
      cp -rn "$record/." "$work/results/"
    fi
    echo "run started $(date -u +%FT%TZ) at $(git rev-parse --short HEAD)" >> "$work/WALL"
    "$seaway" experiment --config experiments/paper.toml --out "$work/results" --jobs 2
    ;;
  pack)
    rm -rf "$work/record.new"
    "$seaway" experiment --config experiments/paper.toml --out "$work/results" --pack "$work/record.new"
    rm -rf "$record"
    mv "$work/record.new" "$record"
    echo "packed into $record: $(du -sh "$record" | cut -f1)"
    ;;
  *)
    echo "usage: experiments/paper-run.sh run|pack [WORK]" >&2
    exit 2
    ;;
esac
