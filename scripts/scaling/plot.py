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
from dataclasses import dataclass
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
    "objects500+composites+steps41.6x": "training objects 40 -> 500, + 2,000 composites, steps x41.6",
    "objects500+composites+steps41.6x+framed_bilateral":
        "training objects 40 -> 500, + 6,000 composites of three kinds, steps x41.6",
}
#: rows that add data of another kind than more rendered objects, beyond what their configs
#: say (a row whose configs add `data.extra_train_roots` is one by its configs, labelled by
#: them): a marker of their own, off the objects and steps curves
EXTRA_DATA_ROWS = {"objects500+mirrored": "+ mirrored objects",
                   "objects500+hardpairs": "hard pairs twice"}
#: the validation curve plotted against the steps (25 templates, monitoring only)
UNSEEN_VAL = "val/unseen/mean/top1/acc30"
#: validations whose metrics.csv rows were lost, recovered elsewhere: steps2x (a second process
#: started on the run by a script error reset the file at step 3,875) from its best.ckpt
#: callback state (the unseen split was the monitor then); steps4x (every resume reset the
#: file, fixed since: MetricsHistory) from the validation lines of the session logs (one decimal)
RECOVERED_VAL = {"objects500+steps2x": {1600: 33.12}, "objects500+steps4x": {3200: 34.2, 6400: 32.5}}


@dataclass(frozen=True)
class RowFacts:
    """What a row trains on, read from its composed configs (their one owner)."""

    objects: int  # training objects per category
    steps: int
    extra_roots: tuple[str, ...]  # data.extra_train_roots: other shape families

    @property
    def families(self) -> str:
        """The shape families of ``extra_roots`` by name ("composite, framed"; "" for none)."""
        # data/<family>_train, the folder scripts/scaling/rows.sh renders a family into
        return ", ".join(Path(r).name.removesuffix("_train") for r in self.extra_roots)

    def extra_label(self, name: str) -> str | None:
        """The label of a row off the objects and steps curves (None: on them)."""
        if name in EXTRA_DATA_ROWS:
            return EXTRA_DATA_ROWS[name]
        if self.extra_roots:
            return f"+ {self.families} shapes, {self.steps:,} steps"
        return None


def row_facts(name: str) -> RowFacts:
    """A row's :class:`RowFacts`, from its composed configs (the last value of a key wins, as
    in fit)."""
    import yaml

    from nope_pl.lit.cli import expand_config_defaults

    out = subprocess.run(["bash", "-c", 'source scripts/scaling/rows.sh && row_configs "$1" '
                          '&& printf "%s\\n" "${ROW_CONFIGS[@]}"', "_", name],
                         cwd=REPO, check=True, capture_output=True, text=True).stdout.split()
    facts: dict = {"extra_roots": ()}
    args = expand_config_defaults(out)
    for flag, path in zip(args, args[1:], strict=False):
        if flag != "--config":
            continue
        cfg = yaml.safe_load((REPO / path).read_text()) or {}
        data = ((cfg.get("data") or {}).get("init_args") or {})
        steps = (cfg.get("trainer") or {}).get("max_steps")
        train = ((data.get("render") or {}).get("objects_per_category") or {}).get("train")
        roots = data.get("extra_train_roots")
        facts.update({k: v for k, v in (("steps", steps), ("objects", train)) if v is not None})
        if roots is not None:
            facts["extra_roots"] = tuple(roots)
    return RowFacts(**facts)


def _mean(table: dict, split: str, k: str, what: str) -> float:
    return table["settings"]["benchmark"][split]["mean"][k][what]


@dataclass(frozen=True)
class Row:
    name: str
    change: str
    facts: RowFacts
    m: dict[str, float]  # Table 1 figures

    @property
    def extra(self) -> str | None:
        return self.facts.extra_label(self.name)


def main() -> None:
    rows = []
    for name, change in ROWS.items():
        path = HERE / f"{name}_table1.json"
        if not path.is_file():
            continue
        t = json.loads(path.read_text())
        rows.append(Row(name, change, row_facts(name), {
            "unseen_top1": _mean(t, "unseen", "top1", "acc30"),
            "unseen_top3": _mean(t, "unseen", "top3", "acc30"),
            "unseen_top5": _mean(t, "unseen", "top5", "acc30"),
            "unseen_median": _mean(t, "unseen", "top1", "median_deg"),
            "novel_top1": _mean(t, "novel_instances", "top1", "acc30"),
        }))
    print("| row | objects/category | steps | change | unseen top-1 | top-3 | top-5 | top-1 median | novel top-1 |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        m = r.m
        print(f"| {r.name} | {r.facts.objects} | {r.facts.steps} | {r.change} | {m['unseen_top1']:.1f} | "
              f"{m['unseen_top3']:.1f} | {m['unseen_top5']:.1f} | {m['unseen_median']:.1f} | {m['novel_top1']:.1f} |")

    fig, ax = plt.subplots(figsize=(9, 4))
    same_steps = [r for r in rows if r.facts.steps == 2400 and r.extra is None]
    xs = [r.facts.objects for r in same_steps]
    other_data = [r for r in rows if r.facts.steps == 2400 and r.extra is not None]
    for key, label in (("unseen_top1", "unseen top-1"), ("unseen_top5", "unseen top-5"),
                       ("novel_top1", "novel instances top-1")):
        line, = ax.plot(xs, [r.m[key] for r in same_steps], marker="o", label=label)
        for r, marker in zip(other_data, "^vD<>", strict=False):  # other data, same steps
            ax.plot([r.facts.objects], [r.m[key]], marker=marker, mfc="none", ls="none",
                    color=line.get_color(), label=f"{label}, {r.extra}")
    ax.axhline(59.8, ls="--", color="grey", label="paper unseen top-1 (59.8)")
    ax.set(xscale="log", xlabel="training objects per category (13 categories)",
           ylabel="Acc30 (%), 337 templates",
           title="Acc30 vs training objects, 2,400 steps\n(longer runs: table1_vs_steps.png)")
    ax.set_xticks(sorted(set(xs)), [str(x) for x in sorted(set(xs))])
    ax.minorticks_off()
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.tight_layout()
    fig.savefig(HERE / "acc_vs_objects.png", dpi=110)

    fig, ax = plt.subplots(figsize=(6, 4))
    for r in rows:
        log = HERE / f"{r.name}_metrics.csv"
        if not log.is_file():
            continue
        # the unseen split by name: `val/acc30` is whichever split the checkpoint monitor follows
        pts = [(int(x["step"]) + 1, float(x[UNSEEN_VAL])) for x in csv.DictReader(log.open())
               if x.get(UNSEEN_VAL)]
        pts = sorted(set(pts) | set(RECOVERED_VAL.get(r.name, {}).items()))
        extra = (f" {r.extra}" if r.extra is not None  # names its steps if not 2,400
                 else f", {r.facts.steps:,} steps" if r.facts.steps != 2400 else "")
        ax.plot(*zip(*pts, strict=True), marker="o", label=f"{r.facts.objects} objects/category{extra}")
    ax.set(xlabel="training step", ylabel="unseen top-1 Acc30 (%), 25 templates",
           title="validation Acc30 vs steps")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(HERE / "acc_vs_steps.png", dpi=110)
    # Table 1 (337 templates) against the steps, the 500-objects rows: the steps curves
    # themselves, the 13 categories alone (solid), with the 2,000 composites (dashed), and with
    # each other set of shape families (dotted, ...; often one point so far)
    fig, ax = plt.subplots(figsize=(9, 4.5))
    by_steps = sorted((r for r in rows if r.facts.objects == 500), key=lambda r: r.facts.steps)
    series = {"": [r for r in by_steps if r.extra is None]}
    for r in by_steps:
        if r.name not in EXTRA_DATA_ROWS and r.facts.extra_roots:
            series.setdefault(f" (+ {r.facts.families})", []).append(r)
    ticks = sorted({r.facts.steps for rs in series.values() for r in rs})
    styles = (("-", "o"), ("--", "o"), (":", "s"), ("-.", "D"))  # reused past four: no series dropped
    for key, label, color in (("unseen_top1", "unseen top-1", "C0"), ("unseen_top5", "unseen top-5", "C1"),
                              ("novel_top1", "novel instances top-1", "C2")):
        for i, (suffix, rs) in enumerate(series.items()):
            ls, marker = styles[i % len(styles)]
            if rs:
                ax.plot([r.facts.steps for r in rs], [r.m[key] for r in rs], marker=marker, ls=ls,
                        color=color, label=label + suffix)
    ax.axhline(59.8, ls="--", color="grey", label="paper unseen top-1 (59.8)")
    ax.set(xscale="log", xlabel="training steps (500 objects/category, batch 64)",
           ylabel="Acc30 (%), Table 1, 337 templates", title="Table 1 vs training steps")
    ax.set_xticks(ticks, [f"{t:,}" for t in ticks], rotation=30)
    ax.minorticks_off()
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))  # off the points
    fig.tight_layout()
    fig.savefig(HERE / "table1_vs_steps.png", dpi=110)
    print(f"plots in {HERE}")


if __name__ == "__main__":
    main()
