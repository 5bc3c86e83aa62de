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

# 2. PIZZA on the same data, DataModule, batch size and steps: the paper's axis-angle head and
#    the 6D head (continuous; the better of the two here)
$PY -m nope_pl fit --config configs/baselines/pizza_quickstart.yaml ${PIZZA_ARGS:-}
PIZZA_RUN=$(latest runs/quickstart/pizza)
$PY -m nope_pl test --config configs/baselines/pizza_quickstart.yaml --ckpt_path "$PIZZA_RUN/checkpoints/best.ckpt"
cp "$(latest runs/quickstart/pizza)/results.md" "$OUT/pizza_table1.md"
cp "$(latest runs/quickstart/pizza)/results.json" "$OUT/pizza_table1.json"
$PY -m nope_pl fit --config configs/baselines/pizza_quickstart.yaml --model.init_args.rotation_head 6d ${PIZZA_ARGS:-}
PIZZA6D_RUN=$(latest runs/quickstart/pizza)
$PY -m nope_pl test --config configs/baselines/pizza_quickstart.yaml --model.init_args.rotation_head 6d \
    --ckpt_path "$PIZZA6D_RUN/checkpoints/best.ckpt"
cp "$(latest runs/quickstart/pizza)/results.md" "$OUT/pizza6d_table1.md"
cp "$(latest runs/quickstart/pizza)/results.json" "$OUT/pizza6d_table1.json"

# 3. Reference points: what a model that ignores the images scores (identity, random template)
for kind in identity random_template; do
  $PY -m nope_pl test --config configs/baselines/prior_quickstart.yaml --model.init_args.kind $kind
  cp "$(latest runs/quickstart/prior)/results.md" "$OUT/prior_${kind}_table1.md"
done

# 4. Table 2: every model on the same occluded queries
$PY -m nope_pl sweep occlusion --ckpt "$NOPE_RUN/checkpoints/best.ckpt" --ckpt "$PIZZA_RUN/checkpoints/best.ckpt" \
    --ckpt "$PIZZA6D_RUN/checkpoints/best.ckpt" --name NOPE --name "PIZZA axis-angle" --name "PIZZA 6D" \
    --ratios 0 0.05 0.1 0.15 0.2 0.25 --out "$OUT/occlusion"

# 5. Why the no-hint template setting scores lower, and the example pose distributions
$PY scripts/reference_frame_analysis.py --ckpt "$NOPE_RUN/checkpoints/best.ckpt" | tee "$OUT/reference_frame_analysis.txt"
$PY scripts/pose_examples.py --ckpt "$NOPE_RUN/checkpoints/best.ckpt" --split-dir data/quickstart/unseen \
    --out "$OUT/pose_examples"
echo "results in $OUT"
