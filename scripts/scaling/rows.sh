# Sourced by the scaling-study scripts (run from the repository root): what a row name means.
#   row_configs NAME          the array ROW_CONFIGS: configs/quickstart.yaml, then
#                             configs/scaling/<part>.yaml for each `+`-joined part, left to
#                             right ("quickstart" alone is the baseline row, no overlay)
#   render_family FAMILY...   the 2,000 training objects of each extra shape family (`render
#                             --source composite|framed|bilateral`) in data/<FAMILY>_train, the
#                             folder the overlays name; a complete render is a no-op, an
#                             interrupted one resumes
row_configs() {
  ROW_CONFIGS=(--config configs/quickstart.yaml)
  [ "$1" = quickstart ] && return 0
  local parts part
  IFS=+ read -ra parts <<< "$1"
  for part in "${parts[@]}"; do
    [ -f "configs/scaling/$part.yaml" ] || { echo "row $1: configs/scaling/$part.yaml not found" >&2; return 2; }
    ROW_CONFIGS+=(--config "configs/scaling/$part.yaml")
  done
}

render_family() {
  local family
  for family in "$@"; do
    "${PY:-.venv/bin/python}" -m nope_pl render --source "$family" --out "data/${family}_train" \
      --train 2000 --splits train --train-categories all --image-size 64
  done
}
