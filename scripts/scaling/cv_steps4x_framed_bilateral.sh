#!/usr/bin/env bash
# The cross-validation of docs/results.md "The next factor": `objects500+composites+steps4x`
# plus both extra shape families (configs/scaling/framed_bilateral.yaml) over the same four
# folds of the 13 training categories. Only the candidate trains: the baseline's folds are
# recorded in docs/results/unet_cv/objects500+composites+steps4x.json, whose configs
# (quickstart + objects500 + composites + steps2x + steps4x, as scripts/scaling/cv_steps4x.sh
# composed them) the candidate's extend by the one overlay. Renders the two families first if
# missing (about 2 min each); then about 50 min per fold on a 2-core CPU, checkpoints every 200
# steps; resumable (scripts/scaling/cv_against_record.sh, the configs read from the baseline's
# record).
#   nohup bash scripts/scaling/cv_steps4x_framed_bilateral.sh > runs/unet_cv/steps4x_framed_bilateral.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/../.."
exec bash scripts/scaling/cv_against_record.sh objects500+composites+steps4x configs/scaling/framed_bilateral.yaml
