"""`python -m nope_pl benchmark --quick`: the one table of side-by-side ratios runs and prints
the batched-vs-loop ratio on a line naming the per-template loop (no timing is asserted)."""

import json
import re

from nope_pl.cli import main


def test_benchmark_quick_prints_every_row_and_the_loop_ratio(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["benchmark", "--quick", "--device", "cpu", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert re.search(r"template bank, unet_cpu: batched is \d+\.\dx faster than the per-template loop", text)
    assert re.search(r"template bank, unet_paper: batched is \d+\.\dx faster than the per-template loop", text)
    table = json.loads(out.read_text())
    rows = {(r["row"], r["a"]) for r in table["rows"]}
    assert ("training pairs/s, CPU U-Net", "cached latents") in rows
    assert ("training pairs/s, CPU U-Net", "torch.compile") in rows  # stated as not run
    assert any(r["row"].startswith("neighbour search") for r in table["rows"])
    assert any(r["row"].startswith("two-way top-40") for r in table["rows"])
    assert any(r["row"].startswith("mirrored pair, top-40") for r in table["rows"])  # what mirror_pair adds
    assert all(r["ratio"] is None or r["ratio"] > 0 for r in table["rows"])
    assert table["device"].startswith("cpu") and table["date"]
    assert out.with_suffix(".md").read_text().count("\n|") >= 8
