#!/usr/bin/env bash
# The composites cross-validation of docs/results.md ("Judging composites in the U-Net's data
# without the unseen categories"): candidate `objects500+composites` fold by fold beside the
# baseline `objects500` (its folds are shared with the hard-pairs study: a fold recorded in
# docs/results/unet_cv/objects500.json is not trained again). Resumable like cv_hardpairs.sh.
#   nohup bash scripts/scaling/cv_composites.sh > runs/unet_cv/composites.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/../.."
PY="${PY:-.venv/bin/python}"
# the extra shape family, once (a complete render is a no-op; an interrupted one resumes)
"$PY" -m nope_pl render --source composite --out data/composite_train --train 2000 \
  --splits train --train-categories all --image-size 64
BASE=(--config configs/quickstart.yaml --config configs/scaling/objects500.yaml)
for k in 0 1 2 3; do
  "$PY" scripts/scaling/category_cv.py objects500 --only "$k" "${BASE[@]}"
  "$PY" scripts/scaling/category_cv.py objects500+composites --only "$k" "${BASE[@]}" \
    --config configs/scaling/composites.yaml
done
