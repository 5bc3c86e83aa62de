#!/usr/bin/env bash
# nope_general's rule of 2026-12-25 (docs/results.md, "Shipped models"): the 1,600-step fine-tune
# from nope_protocol against the same fine-tune at 3,200 steps (configs/shipped/nope_general_steps2x.yaml),
# both in the benchmark setting on the novel instances of data/general alone (objects of its training categories never
# trained on; the unseen objects of its Table 1 are not evaluated), 337 templates, test's
# ranking (two-way top-40 + the mirrored pair). Writes docs/results/shipped/general_steps2x/
# {shipped,candidate}.{md,json}; the verdict is read from them by the rule (>= 1.0 point top-1).
# Resumable: the fit continues from its last.ckpt, a written table is not measured again.
# About 16 min of fit + 2 x ~6 min of test on a 2-core CPU.
#   nohup bash scripts/shipped/judge_general_steps2x.sh > runs/judge_general_steps2x.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/../.."
PY="${PY:-.venv/bin/python}"
OUT=docs/results/shipped/general_steps2x
RUNS=runs/judge_general_steps2x
CONFIGS=(--config configs/quickstart.yaml --config configs/shipped/nope_general.yaml
         --config configs/shipped/nope_general_steps2x.yaml)
NOVEL=(--data.init_args.eval_splits '[novel_instances]' --model.init_args.test_settings '[benchmark]')
mkdir -p "$OUT" "$RUNS"
latest() { ls -td "$1"/version_* 2>/dev/null | head -1; }
logger() { echo "[{class_path: lightning.pytorch.loggers.CSVLogger, init_args: {save_dir: $RUNS, name: $1}}]"; }
# table NAME ARGS...: `test ARGS` on the novel instances -> $OUT/NAME.{md,json}, unless there
table() {
  local name=$1 run
  shift
  [ -f "$OUT/$name.json" ] && return
  "$PY" -m nope_pl test "$@" "${NOVEL[@]}" --trainer.default_root_dir "$RUNS/$name" \
    --trainer.logger "$(logger "$name")"
  run=$(latest "$RUNS/$name")
  cp "$run/results.md" "$OUT/$name.md"
  cp "$run/results.json" "$OUT/$name.json"
}
CANDIDATE=$(latest runs/nope_general_steps2x/nope || true)
if [ -z "$CANDIDATE" ] || [ ! -f "$CANDIDATE/val_summary.md" ]; then
  "$PY" -m nope_pl fit "${CONFIGS[@]}" --ckpt_path last
  CANDIDATE=$(latest runs/nope_general_steps2x/nope)
fi
table shipped --ckpt_path nope_general
table candidate "${CONFIGS[@]}" --ckpt_path "$CANDIDATE/checkpoints/last.ckpt"
"$PY" - "$OUT" <<'PYEOF'
import json, sys
from pathlib import Path
out = Path(sys.argv[1])
acc = {}
for name in ("shipped", "candidate"):
    split = json.loads((out / f"{name}.json").read_text())["settings"]["benchmark"]["novel_instances"]
    acc[name] = split["mean"]["top1"]["acc30"]
    print(f"{name}: novel instances top-1 Acc30 {acc[name]:.2f} (category mean), "
          f"top-3 {split['mean']['top3']['acc30']:.2f}, top-5 {split['mean']['top5']['acc30']:.2f}, "
          f"median {split['mean']['top1']['median_deg']:.1f}, flips {split['mean']['top1']['flip150']:.1f} %")
gain = acc["candidate"] - acc["shipped"]
print(f"candidate - shipped: {gain:+.2f}: " + ("ADOPTED (>= 1.0)" if gain >= 1.0 else "not adopted (< 1.0)"))
PYEOF
