#!/usr/bin/env bash
# The framed-composites cross-validation of docs/results.md ("Judging framed composites in the
# U-Net's data"), resumable (scripts/scaling/cv_candidate.sh); the baseline is the adopted
# `objects500+composites`, whose four folds are recorded.
#   nohup bash scripts/scaling/cv_framed.sh > runs/unet_cv/framed.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/../.."
exec bash scripts/scaling/cv_candidate.sh objects500+composites+framed configs/scaling/framed.yaml objects500+composites
