"""Plots and the Markdown table of the scaling study from docs/results/scaling/.

    .venv/bin/python scripts/scaling/plot.py

Reads every ``<row>_table1.json`` (Table 1 of the row's last checkpoint, 337 templates,
benchmark setting) and ``<row>_metrics.csv`` (its training log); writes
``acc_vs_objects.png``, ``acc_vs_steps.png`` (validation), ``table1_vs_steps.png`` and prints
the table of docs/results.md.
Rows are listed in ``ROWS`` with the factor they change.
"""

from __future__ import annotations

import csv
import json
import subprocess
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
HERE = REPO / "docs" / "results" / "scaling"
#: row name -> what it changes vs the quickstart (its objects per category and steps are read
#: from the row's configs, their one owner: `row_configs` of scripts/scaling/rows.sh)
ROWS = {
    "quickstart": "baseline",
    "objects150": "training objects 40 -> 150",
    "objects500": "training objects 40 -> 500",
    "objects500+steps2x": "training objects 40 -> 500, steps x2",
    "objects500+steps4x": "training objects 40 -> 500, steps x4",
    "objects500+mirrored": "training objects 40 -> 500, + the mirror of each",
    "objects500+hardpairs": "training objects 40 -> 500, pairs >= 120 deg twice",
    "objects500+composites+steps2.6x": "training objects 40 -> 500, + 2,000 composites, steps x2.6",
    "objects500+composites+steps5.2x": "training objects 40 -> 500, + 2,000 composites, steps x5.2",
    "objects500+composites+steps10.4x": "training objects 40 -> 500, + 2,000 composites, steps x10.4",
    "objects500+composites+steps20.8x": "training objects 40 -> 500, + 2,000 composites, steps x20.8",
}
#: rows that add data of another kind than more rendered objects: a marker of their own, off
#: the objects and steps curves
EXTRA_DATA_ROWS = {"objects500+mirrored": "+ mirrored objects",
                   "objects500+hardpairs": "hard pairs twice",
                   "objects500+composites+steps2.6x": "+ 2,000 composites, 6,300 steps",
                   "objects500+composites+steps5.2x": "+ 2,000 composites, 12,600 steps",
                   "objects500+composites+steps10.4x": "+ 2,000 composites, 25,200 steps",
                   "objects500+composites+steps20.8x": "+ 2,000 composites, 50,400 steps"}
#: validations whose metrics.csv rows were lost, recovered elsewhere: steps2x (a second process
#: started on the run by a script error reset the file at step 3,875) from its best.ckpt
#: callback state; steps4x (every resume reset the file, fixed since: MetricsHistory) from the
#: validation lines of the session logs (one decimal)
RECOVERED_VAL = {"objects500+steps2x": {1600: 33.12}, "objects500+steps4x": {3200: 34.2, 6400: 32.5}}


def row_facts(name: str) -> tuple[int, int]:
    """(training objects per category, training steps) of a row, from its composed configs."""
    import yaml

    from nope_pl.lit.cli import expand_config_defaults

    out = subprocess.run(["bash", "-c", 'source scripts/scaling/rows.sh && row_configs "$1" '
                          '&& printf "%s\\n" "${ROW_CONFIGS[@]}"', "_", name],
                         cwd=REPO, check=True, capture_output=True, text=True).stdout.split()
    facts: dict[str, int] = {}
    args = expand_config_defaults(out)
    for flag, path in zip(args, args[1:], strict=False):
        if flag != "--config":
            continue
        cfg = yaml.safe_load((REPO / path).read_text()) or {}
        steps = (cfg.get("trainer") or {}).get("max_steps")
        train = ((((cfg.get("data") or {}).get("init_args") or {}).get("render") or {})
                 .get("objects_per_category") or {}).get("train")
        facts.update({k: v for k, v in (("steps", steps), ("objects", train)) if v is not None})
    return facts["objects"], facts["steps"]


def _mean(table: dict, split: str, k: str, what: str) -> float:
    return table["settings"]["benchmark"][split]["mean"][k][what]


def main() -> None:
    rows = []
    for name, change in ROWS.items():
        path = HERE / f"{name}_table1.json"
        if not path.is_file():
            continue
        objects, steps = row_facts(name)
        t = json.loads(path.read_text())
        rows.append((name, objects, steps, change, {
            "unseen_top1": _mean(t, "unseen", "top1", "acc30"),
            "unseen_top3": _mean(t, "unseen", "top3", "acc30"),
            "unseen_top5": _mean(t, "unseen", "top5", "acc30"),
            "unseen_median": _mean(t, "unseen", "top1", "median_deg"),
            "novel_top1": _mean(t, "novel_instances", "top1", "acc30"),
        }))
    print("| row | objects/category | steps | change | unseen top-1 | top-3 | top-5 | top-1 median | novel top-1 |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, objects, steps, change, m in rows:
        print(f"| {name} | {objects} | {steps} | {change} | {m['unseen_top1']:.1f} | {m['unseen_top3']:.1f} | "
              f"{m['unseen_top5']:.1f} | {m['unseen_median']:.1f} | {m['novel_top1']:.1f} |")

    fig, ax = plt.subplots(figsize=(9, 4))
    same_steps = [r for r in rows if r[2] == 2400 and r[0] not in EXTRA_DATA_ROWS]
    xs = [r[1] for r in same_steps]
    for key, label in (("unseen_top1", "unseen top-1"), ("unseen_top5", "unseen top-5"),
                       ("novel_top1", "novel instances top-1")):
        line, = ax.plot(xs, [r[4][key] for r in same_steps], marker="o", label=label)
        for r in rows:
            if r[0] in EXTRA_DATA_ROWS:  # other data at the same count: a triangle
                ax.plot([r[1]], [r[4][key]], marker="^", mfc="none", color=line.get_color(),
                        label=f"{label}, {EXTRA_DATA_ROWS[r[0]]}")
            elif r[2] != 2400:  # the same data, longer: an open marker of the same colour
                ax.plot([r[1]], [r[4][key]], marker="s", mfc="none", color=line.get_color(),
                        label=f"{label}, {r[2]:,} steps")
    ax.axhline(59.8, ls="--", color="grey", label="paper unseen top-1 (59.8)")
    ax.set(xscale="log", xlabel="training objects per category (13 categories)",
           ylabel="Acc30 (%), 337 templates", title="Acc30 vs training objects (lines: 2,400 steps)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.tight_layout()
    fig.savefig(HERE / "acc_vs_objects.png", dpi=110)

    fig, ax = plt.subplots(figsize=(6, 4))
    for name, objects, steps, *_ in rows:
        log = HERE / f"{name}_metrics.csv"
        if not log.is_file():
            continue
        pts = [(int(r["step"]) + 1, float(r["val/acc30"])) for r in csv.DictReader(log.open())
               if r.get("val/acc30")]
        pts = sorted(set(pts) | set(RECOVERED_VAL.get(name, {}).items()))
        extra = (f" {EXTRA_DATA_ROWS[name]}" if name in EXTRA_DATA_ROWS  # names its steps if not 2,400
                 else f", {steps:,} steps" if steps != 2400 else "")
        ax.plot(*zip(*pts, strict=True), marker="o", label=f"{objects} objects/category{extra}")
    ax.set(xlabel="training step", ylabel="unseen top-1 Acc30 (%), 25 templates",
           title="validation Acc30 vs steps")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(HERE / "acc_vs_steps.png", dpi=110)
    # Table 1 (337 templates) against the steps, the 500-objects rows: the steps curves
    # themselves, the 13 categories alone (solid) and with the 2,000 composites (dashed)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    series = {"": sorted((r for r in rows if r[1] == 500 and r[0] not in EXTRA_DATA_ROWS),
                         key=lambda r: r[2]),
              " (+ composites)": sorted((r for r in rows if "+composites+" in r[0]), key=lambda r: r[2])}
    ticks = sorted({r[2] for rs in series.values() for r in rs})
    for key, label, color in (("unseen_top1", "unseen top-1", "C0"), ("unseen_top5", "unseen top-5", "C1"),
                              ("novel_top1", "novel instances top-1", "C2")):
        for (suffix, rs), ls in zip(series.items(), ("-", "--"), strict=True):
            if rs:
                ax.plot([r[2] for r in rs], [r[4][key] for r in rs], marker="o", ls=ls, color=color,
                        label=label + suffix)
    ax.axhline(59.8, ls="--", color="grey", label="paper unseen top-1 (59.8)")
    ax.set(xscale="log", xlabel="training steps (500 objects/category, batch 64)",
           ylabel="Acc30 (%), Table 1, 337 templates", title="Table 1 vs training steps")
    ax.set_xticks(ticks, [f"{t:,}" for t in ticks], rotation=30)
    ax.minorticks_off()
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(HERE / "table1_vs_steps.png", dpi=110)
    print(f"plots in {HERE}")


if __name__ == "__main__":
    main()
