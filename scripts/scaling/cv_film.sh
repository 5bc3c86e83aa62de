#!/usr/bin/env bash
# The FiLM-conditioning cross-validation of docs/results.md ("Judging FiLM against
# cross-attention"), resumable (scripts/scaling/cv_candidate.sh); the baseline is the adopted
# `objects500+composites`, whose four folds are recorded.
#   nohup bash scripts/scaling/cv_film.sh > runs/unet_cv/film.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/../.."
exec bash scripts/scaling/cv_candidate.sh objects500+composites+film configs/scaling/film.yaml objects500+composites
