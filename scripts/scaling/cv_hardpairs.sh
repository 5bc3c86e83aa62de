#!/usr/bin/env bash
# The hard-pairs cross-validation of docs/results.md ("Judging hard pairs without the unseen
# categories"), resumable (scripts/scaling/cv_candidate.sh).
#   nohup bash scripts/scaling/cv_hardpairs.sh > runs/unet_cv/hardpairs.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/../.."
exec bash scripts/scaling/cv_candidate.sh objects500+hardpairs configs/scaling/hardpairs.yaml
