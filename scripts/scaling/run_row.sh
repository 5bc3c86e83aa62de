#!/usr/bin/env bash
# One row of the scaling study (docs/results.md, "Scaling study"): train the quickstart recipe
# with one overlay, then Table 1 of its LAST checkpoint (no checkpoint selection: the unseen
# categories must stay untouched by any choice, and best.ckpt followed them until 2026-12-25).
#   bash scripts/scaling/run_row.sh objects150            # configs/scaling/objects150.yaml
#   bash scripts/scaling/run_row.sh quickstart            # the baseline row (no overlay)
#   bash scripts/scaling/run_row.sh objects500+steps2x    # overlays composed left to right
# Resumable: re-running the same command continues an interrupted fit (--ckpt_path last) and
# skips a finished one. Figures land in docs/results/scaling/<name>_table1.{md,json}.
set -euo pipefail
cd "$(dirname "$0")/../.."
NAME="$1"; shift || true
PY="${PY:-.venv/bin/python}"
source scripts/scaling/rows.sh
row_configs "$NAME"
CONFIGS=("${ROW_CONFIGS[@]}")
render_extra_roots "${CONFIGS[@]}"  # the extra shape families the row names; a complete render is a no-op
RUN_DIR=runs/quickstart/nope
if [ "$NAME" != "quickstart" ]; then
  RUN_DIR="runs/scaling/$NAME/nope"
  if [[ "$NAME" == *+* ]]; then  # a composed row logs into its own run folder
    CONFIGS+=(--trainer.default_root_dir "runs/scaling/$NAME")
    CONFIGS+=(--trainer.logger '[{class_path: lightning.pytorch.loggers.CSVLogger, init_args: {save_dir: runs/scaling/'"$NAME"', name: nope}}]')
  fi
fi
OUT=docs/results/scaling
mkdir -p "$OUT"
latest() { ls -td "$1"/version_* 2>/dev/null | head -1; }
RUN=$(latest "$RUN_DIR" || true)
if [ -z "$RUN" ] || [ ! -f "$RUN/val_summary.md" ]; then
  "$PY" -m nope_pl fit "${CONFIGS[@]}" --ckpt_path last "$@"
  RUN=$(latest "$RUN_DIR")
fi
# the forward ranking (two_way 0), as every row since the study began, so the rows compare; the
# shipped models' Table 1 uses test's default (two-way top-40 since 2026-12-20)
"$PY" -m nope_pl test "${CONFIGS[@]}" --ckpt_path "$RUN/checkpoints/last.ckpt" \
  --model.init_args.test_settings '[benchmark]' --model.init_args.two_way 0 \
  --trainer.logger '[{class_path: lightning.pytorch.loggers.CSVLogger, init_args: {save_dir: '"$(dirname "$RUN_DIR")"', name: nope_test}}]'
TEST_RUN=$(latest "$(dirname "$RUN_DIR")/nope_test")
cp "$TEST_RUN/results.md" "$OUT/${NAME}_table1.md"
cp "$TEST_RUN/results.json" "$OUT/${NAME}_table1.json"
cp "$RUN/metrics.csv" "$OUT/${NAME}_metrics.csv"
echo "row $NAME: $OUT/${NAME}_table1.md (checkpoint $RUN/checkpoints/last.ckpt)"
