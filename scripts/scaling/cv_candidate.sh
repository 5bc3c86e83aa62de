#!/usr/bin/env bash
# A candidate recipe against a baseline recipe, fold by fold over the held-out TRAINING
# categories (docs/results.md, "Judging hard pairs without the unseen categories"): baseline
# fold k, then candidate fold k, so that an interrupted study still has paired folds.
# The baseline is `objects500` unless a third argument names another row of configs/scaling
# (overlays joined by `+`, composed left to right after configs/quickstart.yaml:
# row_configs in scripts/scaling/rows.sh); the candidate is the baseline plus OVERLAY.
# The extra shape families the composed configs name are rendered first (render_extra_roots).
# Resumable: a fold recorded in docs/results/unet_cv/NAME.json is not trained again (the
# baseline's folds are shared by every candidate), an interrupted one resumes.
#   bash scripts/scaling/cv_candidate.sh NAME OVERLAY.yaml [BASELINE]
#   e.g. bash scripts/scaling/cv_candidate.sh objects500+hardpairs configs/scaling/hardpairs.yaml
#        bash scripts/scaling/cv_candidate.sh objects500+composites+framed configs/scaling/framed.yaml objects500+composites
set -euo pipefail
[ $# -eq 2 ] || [ $# -eq 3 ] || { echo "usage: $0 NAME OVERLAY.yaml [BASELINE]" >&2; exit 2; }
NAME=$1 OVERLAY=$2 BASELINE=${3:-objects500}
[ -f "$OVERLAY" ] || { echo "$0: overlay $OVERLAY not found" >&2; exit 2; }
cd "$(dirname "$0")/../.."
PY="${PY:-.venv/bin/python}"
source scripts/scaling/rows.sh
row_configs "$BASELINE" || { echo "$0: baseline $BASELINE is not a row of configs/scaling" >&2; exit 2; }
BASE=("${ROW_CONFIGS[@]}")
render_extra_roots "${BASE[@]}" --config "$OVERLAY"  # a complete render is a no-op
for k in 0 1 2 3; do
  "$PY" scripts/scaling/category_cv.py "$BASELINE" --only "$k" "${BASE[@]}"
  "$PY" scripts/scaling/category_cv.py "$NAME" --only "$k" "${BASE[@]}" --config "$OVERLAY"
done
