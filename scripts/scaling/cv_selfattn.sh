#!/usr/bin/env bash
# The self-attention cross-validation of docs/results.md ("Judging self-attention in the
# U-Net"), resumable (scripts/scaling/cv_candidate.sh); the baseline is the adopted
# `objects500+composites`, whose four folds are recorded.
#   nohup bash scripts/scaling/cv_selfattn.sh > runs/unet_cv/selfattn.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/../.."
exec bash scripts/scaling/cv_candidate.sh objects500+composites+selfattn configs/scaling/selfattn.yaml objects500+composites
