#!/usr/bin/env bash
# A candidate recipe against a baseline whose four folds are already recorded
# (docs/results/unet_cv/BASELINE.json, complete): only the candidate trains, over the same four
# folds of the 13 training categories (docs/results.md, "Judging hard pairs without the unseen
# categories"). The candidate is the baseline's recorded configs plus OVERLAY, recorded as
# BASELINE+<overlay's name> (what scripts/scaling/plot_cv.py pairs it with). The extra shape
# families the configs name are rendered first (render_extra_roots in scripts/scaling/rows.sh,
# a complete render is a no-op). Resumable (scripts/scaling/category_cv.py: a recorded fold is
# skipped, an interrupted one resumes from its last.ckpt).
# ONLY="0 3" runs those folds only (the summary is marked incomplete until all four are).
#   bash scripts/scaling/cv_against_record.sh BASELINE OVERLAY.yaml
#   e.g. bash scripts/scaling/cv_against_record.sh objects500+composites+steps4x configs/scaling/framed_bilateral.yaml
set -euo pipefail
[ $# -eq 2 ] || { echo "usage: $0 BASELINE OVERLAY.yaml" >&2; exit 2; }
cd "$(dirname "$0")/../.."
RECORD=docs/results/unet_cv/$1.json OVERLAY=$2
[ -f "$OVERLAY" ] || { echo "$0: overlay $OVERLAY not found" >&2; exit 2; }
NAME=$1+$(basename "$OVERLAY" .yaml)
PY="${PY:-.venv/bin/python}"
BASE_ARGS=$("$PY" - "$RECORD" <<'PYEOF'
import json, sys
path = sys.argv[1]
try:
    record = json.load(open(path))
except OSError as err:
    sys.exit(f"baseline record {path}: {err.strerror}")
if not record.get("complete"):
    sys.exit(f"baseline record {path}: incomplete, no verdict can be read against it")
print(" ".join(f"--config {config}" for config in record["configs"]))
PYEOF
) || exit 2
read -ra BASE <<< "$BASE_ARGS"
source scripts/scaling/rows.sh
render_extra_roots "${BASE[@]}" --config "$OVERLAY"
read -ra ONLY_ARGS <<< "${ONLY:+--only $ONLY}"
exec "$PY" scripts/scaling/category_cv.py "$NAME" "${BASE[@]}" --config "$OVERLAY" "${ONLY_ARGS[@]}"
