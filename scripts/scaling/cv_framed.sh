#!/usr/bin/env bash
# The framed-composites cross-validation of docs/results.md ("Judging framed composites in the
# U-Net's data"), resumable (scripts/scaling/cv_candidate.sh); the baseline is the adopted
# `objects500+composites`, whose four folds are recorded.
#   nohup bash scripts/scaling/cv_framed.sh > runs/unet_cv/framed.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/../.."
source scripts/scaling/rows.sh
# the two extra shape families, once (a complete render is a no-op; an interrupted one resumes)
render_family composite framed
exec bash scripts/scaling/cv_candidate.sh objects500+composites+framed configs/scaling/framed.yaml objects500+composites
