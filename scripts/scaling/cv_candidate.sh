#!/usr/bin/env bash
# A candidate recipe against the baseline `objects500`, fold by fold over the held-out TRAINING
# categories (docs/results.md, "Judging hard pairs without the unseen categories"): baseline
# fold k, then candidate fold k, so that an interrupted study still has paired folds.
# Resumable: a fold recorded in docs/results/unet_cv/NAME.json is not trained again (the
# baseline's folds are shared by every candidate), an interrupted one resumes.
#   bash scripts/scaling/cv_candidate.sh NAME OVERLAY.yaml
#   e.g. bash scripts/scaling/cv_candidate.sh objects500+hardpairs configs/scaling/hardpairs.yaml
set -euo pipefail
[ $# -eq 2 ] || { echo "usage: $0 NAME OVERLAY.yaml" >&2; exit 2; }
NAME=$1 OVERLAY=$2
[ -f "$OVERLAY" ] || { echo "$0: overlay $OVERLAY not found" >&2; exit 2; }
cd "$(dirname "$0")/../.."
PY="${PY:-.venv/bin/python}"
BASE=(--config configs/quickstart.yaml --config configs/scaling/objects500.yaml)
for k in 0 1 2 3; do
  "$PY" scripts/scaling/category_cv.py objects500 --only "$k" "${BASE[@]}"
  "$PY" scripts/scaling/category_cv.py "$NAME" --only "$k" "${BASE[@]}" --config "$OVERLAY"
done
