# Sourced by the scaling-study scripts (run from the repository root): what a row name means.
#   row_configs NAME          the array ROW_CONFIGS: configs/quickstart.yaml, then
#                             configs/scaling/<part>.yaml for each `+`-joined part, left to
#                             right ("quickstart" alone is the baseline row, no overlay)
#   render_family FAMILY...   the 2,000 training objects of each extra shape family (`render
#                             --source composite|framed|bilateral|faced`) in data/<FAMILY>_train, the
#                             folder the overlays name; a complete render is a no-op, an
#                             interrupted one resumes
#   render_extra_roots ARGS...  render_family for each family the composed configs (`--config
#                             FILE` pairs of ARGS, the last extra_train_roots wins, as in fit)
#                             name as data/<FAMILY>_train; other roots are left to fit, which
#                             names any that is missing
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

render_extra_roots() {
  local families
  families=$("${PY:-.venv/bin/python}" - "$@" <<'PYEOF'
import sys
import yaml
from nope_pl.render.procedural.composite import COMPOSITE_FAMILIES
args, roots = sys.argv[1:], []
for flag, path in zip(args, args[1:]):
    if flag == "--config":
        data = ((yaml.safe_load(open(path)) or {}).get("data") or {}).get("init_args") or {}
        roots = data.get("extra_train_roots", roots)
for root in roots:
    name = root.rstrip("/").split("/")[-1]
    family = name[: -len("_train")]
    if root == f"data/{name}" and name.endswith("_train") and family in COMPOSITE_FAMILIES:
        print(family)
PYEOF
  ) || return 2
  [ -z "$families" ] || render_family $families
}
