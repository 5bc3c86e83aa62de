#!/usr/bin/env bash
# The cross-validation of docs/results.md "Judging faced composites": the fifth shape family
# (configs/scaling/faced.yaml, 2,000 `render --source faced` objects) on the standing recipe,
# `objects500+composites+steps4x+framed_bilateral` at 9,600 steps, over the same four folds of
# the 13 training categories. Only the candidate trains, against that recipe's recorded folds
# (docs/results/unet_cv/objects500+composites+steps4x+framed_bilateral.json). The faced
# objects are rendered first if missing (about 3-4 min on a 2-core CPU). About 50-60 min per
# fold there, checkpoints every 200 steps; resumable (scripts/scaling/cv_against_record.sh).
#   nohup bash scripts/scaling/cv_steps4x_faced.sh > runs/unet_cv/steps4x_faced.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/../.."
exec bash scripts/scaling/cv_against_record.sh objects500+composites+steps4x+framed_bilateral configs/scaling/faced.yaml
