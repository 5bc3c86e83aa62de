#!/usr/bin/env bash
# A candidate recipe against a baseline whose four folds are already recorded
# (docs/results/unet_cv/BASELINE.json, complete): only the candidate trains, over the same four
# folds of the 13 training categories (docs/results.md, "Judging hard pairs without the unseen
# categories"). ROW names the candidate's configs as a row of configs/scaling (overlays joined
# by `+`, composed left to right after configs/quickstart.yaml: row_configs in
# scripts/scaling/rows.sh); NAME is what the candidate is recorded as (the baseline's record
# name plus the one overlay). The extra shape families the configs name are rendered first
# (render_extra_roots, a complete render is a no-op). Resumable (scripts/scaling/category_cv.py:
# a recorded fold is skipped, an interrupted one resumes from its last.ckpt).
#   bash scripts/scaling/cv_against_record.sh NAME ROW BASELINE
#   e.g. bash scripts/scaling/cv_against_record.sh objects500+composites+steps4x+framed_bilateral \
#          objects500+composites+steps2x+steps4x+framed_bilateral objects500+composites+steps4x
set -euo pipefail
[ $# -eq 3 ] || { echo "usage: $0 NAME ROW BASELINE" >&2; exit 2; }
NAME=$1 ROW=$2 BASELINE=docs/results/unet_cv/$3.json
cd "$(dirname "$0")/../.."
PY="${PY:-.venv/bin/python}"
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
row_configs "$ROW" || { echo "$0: $ROW is not a row of configs/scaling" >&2; exit 2; }
render_extra_roots "${ROW_CONFIGS[@]}"
exec "$PY" scripts/scaling/category_cv.py "$NAME" "${ROW_CONFIGS[@]}"
