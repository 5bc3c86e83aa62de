#!/usr/bin/env bash
# The cross-validation of docs/results.md "Model capacity at long steps": the wider U-Net
# bottleneck (configs/scaling/bottleneck128.yaml) on the recipe that stands after the shape
# families' verdict, at 9,600 steps over the same four folds of the 13 training categories.
# Only the candidate trains, against the standing recipe's recorded folds: by default
# `objects500+composites+steps4x` (docs/results/unet_cv/objects500+composites+steps4x.json);
# `FAMILIES=1` puts it on `...+framed_bilateral` instead, the recipe if the shape families were
# adopted. About 55-65 min per fold on a 2-core CPU (1.05-1.3x a step of the narrower U-Net),
# checkpoints every 200 steps; resumable (scripts/scaling/cv_against_record.sh).
#   nohup bash scripts/scaling/cv_steps4x_bottleneck128.sh > runs/unet_cv/steps4x_bottleneck128.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/../.."
BASE=objects500+composites+steps4x
if [ "${FAMILIES:-0}" = 1 ]; then BASE+=+framed_bilateral; fi
exec bash scripts/scaling/cv_against_record.sh "$BASE" configs/scaling/bottleneck128.yaml
