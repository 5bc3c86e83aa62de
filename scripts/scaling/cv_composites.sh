#!/usr/bin/env bash
# The composites cross-validation of docs/results.md ("Judging composites in the U-Net's data
# without the unseen categories"), resumable (scripts/scaling/cv_candidate.sh; the baseline's
# folds are those of the hard-pairs study).
#   nohup bash scripts/scaling/cv_composites.sh > runs/unet_cv/composites.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/../.."
exec bash scripts/scaling/cv_candidate.sh objects500+composites configs/scaling/composites.yaml
