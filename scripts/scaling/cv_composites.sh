#!/usr/bin/env bash
# The composites cross-validation of docs/results.md ("Judging composites in the U-Net's data
# without the unseen categories"), resumable (scripts/scaling/cv_candidate.sh; the baseline's
# folds are those of the hard-pairs study).
#   nohup bash scripts/scaling/cv_composites.sh > runs/unet_cv/composites.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/../.."
PY="${PY:-.venv/bin/python}"
# the extra shape family, once (a complete render is a no-op; an interrupted one resumes)
"$PY" -m nope_pl render --source composite --out data/composite_train --train 2000 \
  --splits train --train-categories all --image-size 64
exec bash scripts/scaling/cv_candidate.sh objects500+composites configs/scaling/composites.yaml
