#!/usr/bin/env bash
# Rebuild results/explorer/ from a finished training folder: copy the runs, then test them with
# the kit's own commands, writing results/explorer/manifest.json (each command, its commit, its
# wall time). Usage: bash scripts/explorer_results.sh RUNS_DIR   (RUNS_DIR from train-explorer)
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS=${1:?give the train-explorer --out folder}
OUT=results/explorer
KIT=${KIT:-.venv/bin/explore-kit}
mkdir -p "$OUT"
for run in "$RUNS"/seed*/; do
  name=$(basename "$run")
  mkdir -p "$OUT/$name"
  cp "$run"/{config.json,best.pt,last.pt,train.csv,validation.csv} "$OUT/$name/"
done
cp "$RUNS/runs.json" "$OUT/runs.json"
commit=$(git rev-parse HEAD)
manifest="$OUT/manifest.json"
echo '{"commit": "'"$commit"'", "commands": [' > "$manifest.tmp"
first=1
run() {  # run one kit command, timed, and note it in the manifest
  local start end
  start=$(date +%s)
  "$KIT" "$@"
  end=$(date +%s)
  [ $first -eq 1 ] || echo ',' >> "$manifest.tmp"
  first=0
  printf '{"command": "explore-kit %s", "wall_s": %d}' "$*" $((end - start)) >> "$manifest.tmp"
}
run compare --policies random,spin,reflex,wall,frontier,"$OUT",results --maps map2,real/tb3_sandbox,real/depot --episodes 50 --out "$OUT"
run compare --policies random,spin,reflex,wall,frontier,"$OUT" --maps maps/heldout --episodes 10 --out "$OUT/heldout"
run compare --policies reflex,frontier,"$OUT" --maps map2,real/tb3_sandbox,real/depot --episodes 50 --sim twin --out "$OUT/twin"
# The explorer and the reflex behind the frontier explorer's safety veto (evaluate/vetoed.py)
run compare --policies reflex,reflex+veto,frontier,"$OUT","$OUT"+veto --maps map2,real/tb3_sandbox,real/depot --episodes 50 --out "$OUT/vetoed"
run compare --policies reflex,reflex+veto,frontier,"$OUT","$OUT"+veto --maps maps/heldout --episodes 10 --out "$OUT/vetoed/heldout"
echo ']}' >> "$manifest.tmp"
mv "$manifest.tmp" "$manifest"
