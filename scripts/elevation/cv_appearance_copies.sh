#!/usr/bin/env bash
# The appearance-copies candidate for the `protocol` head (docs/results.md, "Appearance-augmented
# views for the protocol head"): its data, then the four folds of category_cv.py. Resumable:
# a complete render is a no-op, a finished fold is skipped, the latent copies are cached.
#   bash scripts/elevation/cv_appearance_copies.sh      # ~40 min on an idle 2-core CPU
set -euo pipefail
cd "$(dirname "$0")/../.."
PY="${PY:-.venv/bin/python}"
source scripts/scaling/rows.sh  # render_family
render_family composite
"$PY" scripts/elevation/category_cv.py appearance_copies \
  --config configs/elevation/protocol.yaml --config configs/elevation/protocol_objects500.yaml \
  --config configs/elevation/protocol_composites.yaml --config configs/elevation/protocol_composites_steps2x.yaml \
  --config configs/elevation/read_mirror_average.yaml --config configs/elevation/protocol_appearance_copies.yaml
