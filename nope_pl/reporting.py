"""Paper-style result tables from metric results (pure: returns data and strings, no I/O).

Table 1 of the paper: rows top-k x {Acc30, median}; columns ``novel_instances`` (mean over its
categories), every unseen category and the mean over unseen categories.
"""

from __future__ import annotations

import csv
import io
import math

from nope_pl.metrics import PoseErrorResult

__all__ = ["table1_columns", "table1_rows", "table_to_markdown", "table_to_csv", "results_to_json"]


def table1_columns(results: dict[str, PoseErrorResult], unseen_split: str = "unseen") -> list[tuple[str, str, str]]:
    """(column label, split, group) triples; group is a category name or ``mean``."""
    cols = []
    for split, result in results.items():
        if split == unseen_split:
            cols += [(c, split, c) for c, by_k in result.per_category.items() if by_k[result.topk[0]].count]
            cols.append((f"{split} mean", split, "mean"))
        else:
            cols.append((split, split, "mean"))
    return cols


def _value(result: PoseErrorResult, group: str, k: int, metric: str) -> float:
    stats = result.category_mean[k] if group == "mean" else result.per_category[group][k]
    if metric == "median":
        return stats.median_deg
    if metric == "flips":
        return stats.flip_pct
    return stats.acc_pct[float(metric.removeprefix("acc"))]


def table1_rows(
    results: dict[str, PoseErrorResult], unseen_split: str = "unseen", metrics=("acc30", "median")
) -> tuple[list[str], list[list]]:
    """Header and rows ``[f"top{k} {metric}", value per column...]``."""
    columns = table1_columns(results, unseen_split)
    topk = next(iter(results.values())).topk
    header = ["metric", *[label for label, _, _ in columns]]
    rows = []
    for k in topk:
        for metric in metrics:
            rows.append([f"top{k} {metric}", *[_value(results[s], g, k, metric) for _, s, g in columns]])
    # front/back confusions: share of top-1 errors >= 150 degrees (FLIP_THRESHOLD_DEG)
    rows.append([f"top{topk[0]} flips (%)", *[_value(results[s], g, topk[0], "flips") for _, s, g in columns]])
    return header, rows


def _fmt(v) -> str:
    if isinstance(v, float):
        return "-" if math.isnan(v) else f"{v:.1f}"
    return str(v)


def table_to_markdown(header: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_fmt(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def table_to_csv(header: list[str], rows: list[list]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(header)
    writer.writerows(rows)
    return buf.getvalue()


def results_to_json(results: dict[str, PoseErrorResult]) -> dict:
    """Nested plain dict: split -> group -> top-k -> {count, median_deg, acc<thr>}."""
    out: dict = {}
    for split, result in results.items():
        groups = {**result.per_category, "overall": result.overall, "mean": result.category_mean}
        out[split] = {
            group: {
                f"top{k}": {
                    "count": s.count,
                    "median_deg": None if math.isnan(s.median_deg) else s.median_deg,
                    **{f"acc{t:g}": (None if math.isnan(a) else a) for t, a in s.acc_pct.items()},
                    "flip150": None if math.isnan(s.flip_pct) else s.flip_pct,
                }
                for k, s in by_k.items()
            }
            for group, by_k in groups.items()
            if any(s.count for s in by_k.values())
        }
    return out
