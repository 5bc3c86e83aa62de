#!/usr/bin/env bash
# The hard-pairs cross-validation of docs/results.md ("Judging hard pairs without the unseen
# categories"): baseline and candidate fold by fold, so that an interrupted study still has
# paired folds. Resumable: finished folds are skipped, an interrupted one resumes.
#   nohup bash scripts/scaling/cv_hardpairs.sh > runs/unet_cv/hardpairs.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/../.."
PY="${PY:-.venv/bin/python}"
BASE=(--config configs/quickstart.yaml --config configs/scaling/objects500.yaml)
for k in 0 1 2 3; do
  "$PY" scripts/scaling/category_cv.py objects500 --only "$k" "${BASE[@]}"
  "$PY" scripts/scaling/category_cv.py objects500+hardpairs --only "$k" "${BASE[@]}" \
    --config configs/scaling/hardpairs.yaml
done
