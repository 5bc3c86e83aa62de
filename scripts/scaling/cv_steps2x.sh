#!/usr/bin/env bash
# The steps cross-validation of docs/results.md ("Judging twice the steps for the adopted
# recipe"): `objects500+composites` at 4,800 steps against its recorded 2,400-step folds,
# resumable (scripts/scaling/cv_candidate.sh).
#   nohup bash scripts/scaling/cv_steps2x.sh > runs/unet_cv/steps2x.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/../.."
exec bash scripts/scaling/cv_candidate.sh objects500+composites+steps2x configs/scaling/steps2x.yaml objects500+composites
