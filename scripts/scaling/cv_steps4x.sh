#!/usr/bin/env bash
# The second steps cross-validation of docs/results.md ("Judging four times the steps for the
# adopted recipe"): `objects500+composites` at 9,600 steps against its recorded 4,800-step
# folds (`objects500+composites+steps2x`), resumable (scripts/scaling/cv_candidate.sh; a fold
# is about 60 min on a 2-core CPU, checkpoints every 200 steps).
#   nohup bash scripts/scaling/cv_steps4x.sh > runs/unet_cv/steps4x.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/../.."
exec bash scripts/scaling/cv_candidate.sh objects500+composites+steps4x configs/scaling/steps4x.yaml objects500+composites+steps2x
