#!/usr/bin/env bash
# The wider-bottleneck cross-validation of docs/results.md ("Judging a wider U-Net
# bottleneck"), resumable (scripts/scaling/cv_candidate.sh); the baseline is the adopted
# `objects500+composites`, whose four folds are recorded.
#   nohup bash scripts/scaling/cv_bottleneck.sh > runs/unet_cv/bottleneck.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/../.."
exec bash scripts/scaling/cv_candidate.sh objects500+composites+bottleneck128 configs/scaling/bottleneck128.yaml objects500+composites
