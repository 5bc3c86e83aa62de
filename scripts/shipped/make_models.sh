#!/usr/bin/env bash
# The shipped models, from their recipes to the figures beside them (docs/results.md, "Shipped
# models"). Each step is skipped when its output exists, so an interrupted run resumes.
#   bash scripts/shipped/make_models.sh   # ~5 h on a 2-core CPU after the scaling row (two-way + mirrored pair: Table 1 ~10 min a model)
set -euo pipefail
cd "$(dirname "$0")/../.."
PY="${PY:-.venv/bin/python}"
ROW=objects500+composites+steps41.6x+framed_bilateral
PROTOCOL_CKPT="runs/scaling/$ROW/nope/version_0/checkpoints/last.ckpt"
GENERAL_CKPT=runs/nope_general/nope/version_0/checkpoints/last.ckpt
OUT=docs/results/shipped
mkdir -p "$OUT"
source scripts/scaling/rows.sh  # row_configs, render_family

# 0. A new recipe for nope_protocol supersedes both shipped models (nope_general is fine-tuned
#    from it) and every figure measured with them: those figures move to
#    $OUT/weights_<day the old weights were committed>/ (kept, the docs quote them), with the old
#    models' Table 1 and metadata; the old nope_general run moves aside; the steps below then
#    rebuild. Safe to interrupt and re-run: nothing archived is overwritten.
SHIPPED=nope_pl/assets/models
SHIPPED_ROW=$("$PY" -c 'import json, sys; print(json.load(open(sys.argv[1]))["recipe"]["command"].split()[-1])' \
  "$SHIPPED/nope_protocol/model.json" 2>/dev/null || true)
if [ -n "$SHIPPED_ROW" ] && [ "$SHIPPED_ROW" != "$ROW" ]; then
  DAY=$(git log -1 --format=%cs -- "$SHIPPED/nope_protocol/weights.safetensors" 2>/dev/null || true)
  ARCHIVE="$OUT/weights_${DAY:-$SHIPPED_ROW}"
  echo "nope_protocol's recipe changed ($SHIPPED_ROW -> $ROW): archiving the old figures in $ARCHIVE"
  mkdir -p "$ARCHIVE"
  shopt -s nullglob
  for f in "$OUT"/*; do
    case "$(basename "$f")" in weights_*) continue ;; esac
    [ -e "$ARCHIVE/$(basename "$f")" ] || mv "$f" "$ARCHIVE/"
  done
  shopt -u nullglob
  for name in nope_protocol nope_general; do
    [ -f "$ARCHIVE/${name}_model.json" ] || cp "$SHIPPED/$name/model.json" "$ARCHIVE/${name}_model.json"
    if [ -f "$SHIPPED/$name/table1.md" ]; then
      [ -f "$ARCHIVE/${name}_table1.md" ] || cp "$SHIPPED/$name/table1.md" "$ARCHIVE/${name}_table1.md"
      rm "$SHIPPED/$name/table1.md"  # the steps below ship anew where it is missing
    fi
  done
  [ -f "$ARCHIVE/README.md" ] || cat > "$ARCHIVE/README.md" <<EOF_README
# Figures of the shipped weights of nope_protocol recipe \`$SHIPPED_ROW\` (committed ${DAY:-?})

Replaced when nope_protocol's recipe became \`$ROW\` (docs/results.md, "Shipped models");
nope_general was fine-tuned from the old nope_protocol by configs/shipped/nope_general.yaml.
Every file here was measured with those weights: \`<model>_table1.md\` / \`<model>_model.json\`
are their Table 1 and metadata, the rest the sweeps and settings the docs quote for them.
EOF_README
  if [ -d runs/nope_general ] && [ ! -e "runs/nope_general.$SHIPPED_ROW" ]; then
    mv runs/nope_general "runs/nope_general.$SHIPPED_ROW"
  fi
fi

# One `test` of each shipped model with the elevation head it is paired with (pose's default),
# unless its figures exist: settings_run SUFFIX SETTINGS [more test args]
#   -> $OUT/<model>_SUFFIX.md and .json
settings_run() {
  local suffix=$1 settings=$2 pair name head run
  shift 2
  for pair in nope_protocol:protocol nope_general:general; do
    name=${pair%%:*} head=${pair##*:}
    [ -f "$OUT/${name}_${suffix}.json" ] && continue
    "$PY" -m nope_pl test --ckpt_path "$name" --model.init_args.test_settings "$settings" \
      --model.init_args.elevation_head "$head" "$@"
    run=$(ls -td "runs/shipped/$name/test"/version_* | head -1)
    cp "$run/results.md" "$OUT/${name}_${suffix}.md"
    cp "$run/results.json" "$OUT/${name}_${suffix}.json"
  done
}

# A sweep of both shipped models on the same evaluation pairs, unless its figures exist:
# shipped_sweep KIND -> $OUT/KIND/KIND.json (and .md, .csv, .png)
shipped_sweep() {
  [ -f "$OUT/$1/$1.json" ] || "$PY" -m nope_pl sweep "$1" \
    --ckpt nope_protocol --name nope_protocol --ckpt nope_general --name nope_general \
    --data-root data/quickstart --out "$OUT/$1"
}

# 1. nope_protocol: 500 objects / category + 6,000 composites of three kinds (stacked, framed,
#    bilateral; no benchmark category), 100,800 steps (the data the held-out-category
#    cross-validations adopted, the families on 2026-12-24; the steps doubled by the rules of
#    2026-12-20 and 2026-12-21 in docs/results.md, each fixed before its test figures were
#    known); the last checkpoint, no selection on the unseen categories (run_row.sh renders the
#    composites it trains on; about 10 h on a 2-core CPU where the row is not trained yet).
#    Until this row's Table 1 exists, run nothing else that trains it (the row resumes here).
[ -f "docs/results/scaling/${ROW}_table1.md" ] || bash scripts/scaling/run_row.sh "$ROW"
if [ ! -f nope_pl/assets/models/nope_protocol/table1.md ]; then
  row_configs "$ROW"  # the row's configs, as run_row.sh composes them
  "$PY" scripts/ship_model.py nope_protocol "$PROTOCOL_CKPT" \
    --recipe "bash scripts/scaling/run_row.sh $ROW" "${ROW_CONFIGS[@]}" \
    --notes "The paper's protocol: trained on the 13 training categories only, plus 6,000 composites of primitives of three kinds (no benchmark category); its unseen figures are on categories it never saw."
fi

# 2. The elevation heads: `protocol` (13 training categories + 2,000 random composites, 3,000
#    steps, read with the mirror average) and `general` (all 23 categories + the composites),
#    each chosen by the cross-validation over held-out categories (docs/results.md, "Choosing a
#    head for new categories").
#    Both train on the composites (render_family: a complete render is a no-op).
[ -f nope_pl/assets/elevation/nope_small_kl_protocol.safetensors ] || {
  render_family composite
  "$PY" -m nope_pl fit --config configs/elevation/protocol.yaml \
    --config configs/elevation/protocol_objects500.yaml --config configs/elevation/protocol_composites.yaml \
    --config configs/elevation/protocol_composites_steps2x.yaml --config configs/elevation/read_mirror_average.yaml
  run=$(ls -td runs/elevation_composites_steps2x/protocol/version_* | head -1)
  cp "$run/elevation_head.safetensors" nope_pl/assets/elevation/nope_small_kl_protocol.safetensors
  cp "$run/elevation_head.json" nope_pl/assets/elevation/nope_small_kl_protocol.json
}
[ -f nope_pl/assets/elevation/nope_small_kl_general.safetensors ] || {
  render_family composite
  "$PY" -m nope_pl fit --config configs/elevation/protocol.yaml --config configs/elevation/general.yaml \
    --config configs/elevation/general_composites.yaml
  run=$(ls -td runs/elevation_general_composites/general/version_* | head -1)
  cp "$run/elevation_head.safetensors" nope_pl/assets/elevation/nope_small_kl_general.safetensors
  cp "$run/elevation_head.json" nope_pl/assets/elevation/nope_small_kl_general.json
}
# nope_general: nope_protocol fine-tuned on all 23 categories (configs/shipped/nope_general.yaml),
# paired with the `general` head.
# Trained only while not shipped (a new checkout has the weights but not the run).
if [ ! -f nope_pl/assets/models/nope_general/table1.md ]; then
  [ -f "$GENERAL_CKPT" ] && [ -f runs/nope_general/nope/version_0/val_summary.md ] || \
    "$PY" -m nope_pl fit --config configs/quickstart.yaml --config configs/shipped/nope_general.yaml --ckpt_path last
  "$PY" scripts/ship_model.py nope_general "$GENERAL_CKPT" \
    --recipe "python -m nope_pl fit --config configs/quickstart.yaml --config configs/shipped/nope_general.yaml" \
    --config configs/quickstart.yaml --config configs/shipped/nope_general.yaml \
    --elevation-head general \
    --notes "For users: all 23 procedural categories; its 'unseen' figures are NEW INSTANCES of categories it trained on, not new categories."
fi

# The figures, the most asked-for first (a session may end before the last).
# 3. Table 2 (occlusion) of both models, the paper's protocol.
shipped_sweep occlusion
# 4. Nothing known of the reference, the query's own elevation as evidence
#    (query_elevation_prior; pose's default with nothing known since 2026-12-17): the true
#    elevation (hint) and the estimated one, both shipped models.
settings_run settings_query_prior '[reference_frame_hint, reference_frame_estimated]' \
  --model.init_args.query_elevation_prior true
# 5. What `pose` does with nothing known (its default since 2026-12-17): the marginal with the
#    query's elevation as evidence; beside 4's hint row (like for like).
settings_run marginal_query_prior '[reference_frame_marginal]' --model.init_args.query_elevation_prior true
# 6. Real-photo degradations of the query, both shipped models, the same evaluation pairs.
shipped_sweep degradation

# 7. The full sphere around the reference camera with no elevation head (642 templates): the
#    template-settings comparison's "nothing known, no head" row (the setting reads no head).
settings_run reference_frame '[reference_frame]'

# 9. nope_protocol on the cluttered synthetic BOP set (docs/bop.md): the paper's box crop and the
#    true visible mask; the ranking pose uses. The CAD-template and prior rows do not use the
#    U-Net: the same figures for every weights (a check that the scenes are the same).
"$PY" -m nope_pl bop render --out data/bop_synthetic --scenes 10 --images-per-scene 4
for crop in box visib; do  # the tables beside the weights; the BOP results CSVs stay in runs/
  [ -f "$OUT/bop_synthetic_$crop.json" ] && continue
  "$PY" -m nope_pl bop eval --dataset data/bop_synthetic --ckpt nope_protocol --query-mask "$crop" \
    --out "runs/bop/shipped_$crop"
  cp "runs/bop/shipped_$crop/results.md" "$OUT/bop_synthetic_$crop.md"
  cp "runs/bop/shipped_$crop/results.json" "$OUT/bop_synthetic_$crop.json"
done
# 10. What the distribution tells: its modes, k distinct hypotheses beside the paper's top-k and
#     the confidence (docs/results.md), both models, the Table 1 pairs; the no-image rows once.
#     nope_protocol's novel instances too: the split its `confidence` statistic was chosen on.
for run in nope_protocol:unseen nope_general:unseen nope_protocol:novel_instances; do
  name=${run%%:*} split=${run##*:}
  [ -f "$OUT/ambiguity_${name}_${split}.json" ] || "$PY" scripts/ambiguity_check.py --ckpt "$name" \
    --split "$split" --out "$OUT/ambiguity_${name}_${split}.json"
done
[ -f "$OUT/ambiguity_no_images_unseen.json" ] || "$PY" scripts/ambiguity_check.py --split unseen \
  --baseline-only --out "$OUT/ambiguity_no_images_unseen.json"
# 11. Nothing known of the reference, without the query's elevation: hint vs estimated.
settings_run settings '[reference_frame_hint, reference_frame_estimated]'
# 11b. pose's marginal without the query's elevation (three hypotheses).
settings_run marginal '[reference_frame_marginal]'
echo "shipped models and their figures: nope_pl/assets/models/, $OUT/"
