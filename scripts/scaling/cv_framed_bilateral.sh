#!/usr/bin/env bash
# The cross-validation of docs/results.md "Judging the framed and bilateral composites
# together", resumable (scripts/scaling/cv_candidate.sh); the baseline is the adopted
# `objects500+composites`, whose four folds are recorded.
#   nohup bash scripts/scaling/cv_framed_bilateral.sh > runs/unet_cv/framed_bilateral.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/../.."
exec bash scripts/scaling/cv_candidate.sh objects500+composites+framed_bilateral configs/scaling/framed_bilateral.yaml objects500+composites
