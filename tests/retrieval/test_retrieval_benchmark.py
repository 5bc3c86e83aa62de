"""The retrieval micro-benchmark runs and reports bank and matching times separately."""

from __future__ import annotations

from retrieval_fakes import LATENT_SHAPE

from nope_pl.retrieval.benchmark import benchmark_retrieval


def test_benchmark_retrieval_smoke(fake_unet, capsys):
    result = benchmark_retrieval(
        fake_unet(), LATENT_SHAPE, n_templates=12, batch=2, chunk_size=5, repeats=1, warmup=0
    )
    assert result["n_templates"] == 12 and result["batch"] == 2
    for key in ("bank_s", "distances_s", "match_s", "bank_items_per_s"):
        assert result[key] > 0
    assert "template bank" in capsys.readouterr().out
    grid = benchmark_retrieval(fake_unet(), LATENT_SHAPE, repeats=1, warmup=0, verbose=False)
    assert grid["n_templates"] == 337  # default: the level-2 upper-hemisphere grid
