#!/usr/bin/env bash
# docs/results.md "The query's elevation in the benchmark setting": whether the query's own
# estimated elevation (the protocol head's recipe, read with the mirror average as shipped)
# helps `test`'s benchmark ranking on categories that neither network saw. Over the four folds
# of the 13 training categories: each fold's U-Net (the faced cross-validation,
# scripts/scaling/cv_steps4x_faced.sh, must have run) with the fold's elevation head
# (`composites_steps2x`, the shipped protocol head's recipe; trained here where missing, about
# 7 min a fold on a 2-core CPU), 8 objects per held-out category, two-way top-40 + the mirrored
# pair. Resumable: a trained head and a recorded fold are skipped.
#   nohup bash scripts/elevation/cv_benchmark_query.sh > runs/elevation_cv_benchmark_query.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/../.."
PY="${PY:-.venv/bin/python}"
UNET=objects500+composites+steps4x+framed_bilateral+faced
for k in 0 1 2 3; do
  ls runs/unet_cv/$UNET/fold$k/cv/version_*/checkpoints/last.ckpt > /dev/null 2>&1 || {
    echo "$0: runs/unet_cv/$UNET/fold$k has no last.ckpt: run scripts/scaling/cv_steps4x_faced.sh first" >&2
    exit 2
  }
done
"$PY" scripts/elevation/category_cv.py composites_steps2x --config configs/elevation/protocol.yaml \
  --config configs/elevation/protocol_objects500.yaml --config configs/elevation/protocol_composites.yaml \
  --config configs/elevation/protocol_composites_steps2x.yaml
# --query-std-scale is read by the nothing-known readings only (not with --benchmark)
exec "$PY" scripts/elevation/settings_cv.py benchmark_query_faced --benchmark --unet "$UNET" \
  --head composites_steps2x --objects 8 --query-std-scale 1.0
