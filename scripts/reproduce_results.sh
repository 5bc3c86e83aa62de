#!/usr/bin/env bash
# Reproduce docs/results.md's quickstart tables on the CPU: NOPE and the two PIZZA heads trained
# on the same data, Table 1 of each (NOPE's with the three template settings), the no-image
# reference points, Table 2 (occlusion), the reference-frame analysis, the example pose
# distributions and the 2x-steps NOPE.
#   bash scripts/reproduce_results.sh      # after bash scripts/setup.sh; about 3 h on a 2-core CPU
# Resumable: a step whose output in $OUT exists is skipped, and an interrupted fit continues from
# its last.ckpt (fit --ckpt_path last) in its own run folder $OUT/runs/<model>, so re-running
# the same command after a kill loses at most 200 steps. Start afresh with `rm -rf $OUT`.
# The files carry docs/results/'s names (cp -r runs/results/<file> docs/results/ to update them).
# Every checkpoint is the run's best.ckpt, chosen by `val/acc30` on the NOVEL INSTANCES of the
# training categories (the configs' monitor since 2026-12-25), never on the unseen categories.
# Larger budgets: LightningCLI overrides through NOPE_ARGS / PIZZA_ARGS, with an OUT of their own:
#   OUT=runs/results_6k NOPE_ARGS="--trainer.max_steps 6000" bash scripts/reproduce_results.sh
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PY:-.venv/bin/python}"
OUT="${OUT:-runs/results}"
RUNS="$OUT/runs"
mkdir -p "$RUNS"

latest() { ls -td "$1"/version_* 2>/dev/null | head -1; }
# the trainer overrides that log run NAME into $RUNS/NAME (CSV only; checkpoints beside it)
logger() { echo "[{class_path: lightning.pytorch.loggers.CSVLogger, init_args: {save_dir: $RUNS, name: $1}}]"; }

# fit_model NAME ARGS...: fit unless $RUNS/NAME holds a finished run; resumes a killed one
fit_model() {
  local name=$1 run
  shift
  run=$(latest "$RUNS/$name" || true)
  [ -n "$run" ] && [ -f "$run/val_summary.md" ] && return
  "$PY" -m nope_pl fit "$@" --trainer.default_root_dir "$RUNS/$name" \
    --trainer.logger "$(logger "$name")" --ckpt_path last
}

best() { echo "$(latest "$RUNS/$1")/checkpoints/best.ckpt"; }

# table1 RUN FILE ARGS...: `test ARGS` logged into $RUNS/RUN -> $OUT/FILE.{md,json,csv}, unless there
table1() {
  local run=$1 file=$2
  shift 2
  [ -f "$OUT/$file.json" ] && return
  "$PY" -m nope_pl test "$@" --trainer.default_root_dir "$RUNS/$run" --trainer.logger "$(logger "$run")"
  run=$(latest "$RUNS/$run")
  for ext in md json csv; do cp "$run/results.$ext" "$OUT/$file.$ext"; done
}
# test_model NAME FILE ARGS...: Table 1 of NAME's best.ckpt
test_model() {
  local name=$1 file=$2
  shift 2
  table1 "${name}_test" "$file" "$@" --ckpt_path "$(best "$name")"
}

# capture FILE COMMAND...: COMMAND's output into FILE (whole or not at all), unless FILE has
# content; then print it
capture() {
  local file=$1
  shift
  if [ ! -s "$file" ]; then
    "$@" > "$file.part"
    mv "$file.part" "$file"
  fi
  cat "$file"
}

# 1. NOPE (fit renders data/quickstart when missing); Table 1 in the three template settings:
#    benchmark (true reference pose), reference_frame_hint (its elevation), reference_frame (nothing)
fit_model nope --config configs/quickstart.yaml ${NOPE_ARGS:-}
test_model nope nope_quickstart_table1 --config configs/quickstart.yaml

# 2. PIZZA on the same data, DataModule, batch size and steps: the paper's axis-angle head and
#    the 6D head (continuous; the better of the two here)
fit_model pizza_axis_angle --config configs/baselines/pizza_quickstart.yaml ${PIZZA_ARGS:-}
test_model pizza_axis_angle pizza_axis_angle_quickstart_table1 --config configs/baselines/pizza_quickstart.yaml
PIZZA6D=(--config configs/baselines/pizza_quickstart.yaml --model.init_args.rotation_head 6d)
fit_model pizza_6d "${PIZZA6D[@]}" ${PIZZA_ARGS:-}
test_model pizza_6d pizza_6d_quickstart_table1 "${PIZZA6D[@]}"

# 3. Reference points: what a model that ignores the images scores (identity, random template)
for kind in identity random_template; do
  table1 "prior_$kind" "prior_${kind}_quickstart_table1" \
    --config configs/baselines/prior_quickstart.yaml --model.init_args.kind "$kind"
done

# 4. Table 2: every model on the same occluded queries (the sweep resumes by itself)
[ -f "$OUT/occlusion_quickstart/occlusion.json" ] || "$PY" -m nope_pl sweep occlusion \
  --ckpt "$(best nope)" --ckpt "$(best pizza_axis_angle)" --ckpt "$(best pizza_6d)" \
  --name NOPE --name "PIZZA axis-angle" --name "PIZZA 6D" \
  --ratios 0 0.05 0.1 0.15 0.2 0.25 --out "$OUT/occlusion_quickstart"

# 5. Why the no-hint template setting scores lower, and the example pose distributions
capture "$OUT/reference_frame_analysis.txt" "$PY" scripts/reference_frame_analysis.py --ckpt "$(best nope)"
capture "$OUT/pose_examples.txt" "$PY" scripts/pose_examples.py --ckpt "$(best nope)" \
  --split-dir data/quickstart/unseen --out "$OUT/pose_examples"  # the pairs each rule kept

# 6. A larger NOPE budget: the same recipe and data with the steps (and the cosine schedule) doubled
fit_model nope_2x --config configs/quickstart.yaml --trainer.max_steps 4800 ${NOPE_ARGS:-}
test_model nope_2x nope_2x_table1 --config configs/quickstart.yaml --model.init_args.test_settings '[benchmark]'
echo "results in $OUT"
