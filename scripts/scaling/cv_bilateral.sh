#!/usr/bin/env bash
# The bilateral-composites cross-validation of docs/results.md ("Judging mirror-symmetric
# composites in the U-Net's data"), resumable (scripts/scaling/cv_candidate.sh); the baseline is
# the adopted `objects500+composites` (the framed composites were not adopted), whose four folds
# are recorded.
#   nohup bash scripts/scaling/cv_bilateral.sh > runs/unet_cv/bilateral.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/../.."
exec bash scripts/scaling/cv_candidate.sh objects500+composites+bilateral configs/scaling/bilateral.yaml objects500+composites
