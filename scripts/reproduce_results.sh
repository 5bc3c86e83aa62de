#!/usr/bin/env bash
# Reproduce docs/results.md on the quickstart budget (CPU): NOPE and PIZZA trained on the same
# data, Table 1 for both, the occlusion sweep (Table 2) and example pose distributions.
#   bash scripts/reproduce_results.sh            # after bash scripts/setup.sh
# Larger budgets: pass LightningCLI overrides through NOPE_ARGS / PIZZA_ARGS, e.g.
#   NOPE_ARGS="--trainer.max_steps 6000" bash scripts/reproduce_results.sh
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PY:-.venv/bin/python}"
OUT="${OUT:-runs/results}"
mkdir -p "$OUT"

latest() { ls -td "$1"/version_* | head -1; }

# 1. NOPE: fit (renders data/quickstart when missing), then Table 1 with the best checkpoint
$PY -m nope_pl fit --config configs/quickstart.yaml ${NOPE_ARGS:-}
NOPE_RUN=$(latest runs/quickstart/nope)
$PY -m nope_pl test --config configs/quickstart.yaml --ckpt_path "$NOPE_RUN/checkpoints/best.ckpt"
cp "$(latest runs/quickstart/nope)/results.md" "$OUT/nope_table1.md"
cp "$(latest runs/quickstart/nope)/results.json" "$OUT/nope_table1.json"

# 2. PIZZA on the same data and DataModule
$PY -m nope_pl fit --config configs/baselines/pizza_quickstart.yaml ${PIZZA_ARGS:-}
PIZZA_RUN=$(latest runs/quickstart/pizza)
$PY -m nope_pl test --config configs/baselines/pizza_quickstart.yaml --ckpt_path "$PIZZA_RUN/checkpoints/best.ckpt"
cp "$(latest runs/quickstart/pizza)/results.md" "$OUT/pizza_table1.md"
cp "$(latest runs/quickstart/pizza)/results.json" "$OUT/pizza_table1.json"

# 3. Table 2: both models on the same occluded queries
$PY -m nope_pl sweep occlusion --ckpt "$NOPE_RUN/checkpoints/best.ckpt" --ckpt "$PIZZA_RUN/checkpoints/best.ckpt" \
    --name NOPE --name PIZZA --ratios 0 0.05 0.1 0.15 0.2 0.25 --out "$OUT/occlusion"

# 4. Example pose distributions (unseen split): symmetric bottle, mug, asymmetric objects
python_idx() { $PY -c "import json,sys; m=json.load(open('data/quickstart/unseen/metaData_shapeNet.json')); print([i for i,r in enumerate(m) if r['category_name']=='$1'][${2:-0}])"; }
for cat in bottle mug guitar pistol clock; do
  $PY -m nope_pl pose --ckpt "$NOPE_RUN/checkpoints/best.ckpt" --record "data/quickstart/unseen:$(python_idx $cat)" \
      --ref-view 0 --query-view 5 --templates benchmark --out "$OUT/pose_$cat"
done
echo "results in $OUT"
