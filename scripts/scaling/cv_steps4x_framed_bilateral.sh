#!/usr/bin/env bash
# The cross-validation of docs/results.md "Judging the framed and bilateral composites at four
# times the steps": `objects500+composites+steps4x` plus both extra shape families
# (configs/scaling/framed_bilateral.yaml) over the same four folds of the 13 training
# categories. Only the candidate trains: the baseline's folds are recorded in
# docs/results/unet_cv/objects500+composites+steps4x.json, whose configs (quickstart +
# objects500 + composites + steps2x + steps4x, as scripts/scaling/cv_steps4x.sh composed them)
# the candidate's extend by the one overlay. Renders the two families first if missing (about
# 2 min each); then about 50 min per fold on a 2-core CPU, checkpoints every 200 steps;
# resumable (scripts/scaling/category_cv.py: a recorded fold is skipped, an interrupted one
# resumes).
#   nohup bash scripts/scaling/cv_steps4x_framed_bilateral.sh > runs/unet_cv/steps4x_framed_bilateral.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/../.."
PY="${PY:-.venv/bin/python}"
BASELINE=docs/results/unet_cv/objects500+composites+steps4x.json
"$PY" - "$BASELINE" <<'PYEOF' || exit 2
import json, sys
path = sys.argv[1]
try:
    record = json.load(open(path))
except OSError as err:
    sys.exit(f"baseline record {path}: {err.strerror}")
if not record.get("complete"):
    sys.exit(f"baseline record {path}: incomplete, no verdict can be read against it")
PYEOF
source scripts/scaling/rows.sh
row_configs objects500+composites+steps2x+steps4x+framed_bilateral
render_extra_roots "${ROW_CONFIGS[@]}"  # a complete render is a no-op
exec "$PY" scripts/scaling/category_cv.py objects500+composites+steps4x+framed_bilateral "${ROW_CONFIGS[@]}"
