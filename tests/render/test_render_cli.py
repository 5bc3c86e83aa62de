"""``python -m nope_pl render`` / ``preview``: options, config files, outputs."""

import json
from pathlib import Path

import cv2
import pytest

from nope_pl.cli import main as nope_main
from nope_pl.render import METADATA_NAME, egl_available
from nope_pl.render.cli import resolve_render_options

_OK, _WHY = egl_available()
needs_gl = pytest.mark.skipif(not _OK, reason=f"EGL unavailable: {_WHY[:200]}")
CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "render"


def test_config_file_then_command_line(tmp_path):
    cfg = tmp_path / "r.yaml"
    cfg.write_text("image_size: 96\nseed: 4\nobjects_per_category: {train: 7, unseen: 2}\n")
    opts = resolve_render_options(
        ["--config", str(cfg), "--out", str(tmp_path / "o"), "--unseen", "3", "--workers", "0"]
    )
    assert opts["image_size"] == 96 and opts["seed"] == 4 and opts["workers"] == 0
    assert opts["objects_per_category"] == {"train": 7, "unseen": 3}
    opts = resolve_render_options(["--out", "x", "--objects-per-category", "5", "--train", "9"])
    assert opts["objects_per_category"] == {"train": 9, "novel_instances": 5, "unseen": 5}
    with pytest.raises(SystemExit):
        resolve_render_options(["--out", "x"])


@pytest.mark.parametrize("name", ["quickstart.yaml", "paper.yaml", "smoke.yaml"])
def test_shipped_configs_resolve(name):
    opts = resolve_render_options(["--config", str(CONFIGS / name)])
    assert set(opts["objects_per_category"]) == {"train", "novel_instances", "unseen"}
    assert opts["out_dir"].parts[0] == "data"  # relative: no machine-specific paths


def test_quickstart_config_is_the_agreed_scale():
    opts = resolve_render_options(["--config", str(CONFIGS / "quickstart.yaml")])
    assert opts["image_size"] == 64
    assert opts["objects_per_category"] == {"train": 40, "novel_instances": 4, "unseen": 5}
    paper = resolve_render_options(["--config", str(CONFIGS / "paper.yaml")])
    assert paper["image_size"] == 256
    assert paper["objects_per_category"] == {"train": 1000, "novel_instances": 50, "unseen": 100}


@needs_gl
def test_render_subcommand_writes_a_dataset(tmp_path, capsys):
    out = tmp_path / "ds"
    rc = nope_main(
        [
            "render",
            "--out",
            str(out),
            "--objects-per-category",
            "1",
            "--categories",
            "mug,lamp",
            "--image-size",
            "32",
            "--workers",
            "0",
            "--no-progress",
        ]
    )
    assert rc == 0
    assert "unseen: 1 objects" in capsys.readouterr().out
    assert len(json.loads((out / "train" / METADATA_NAME).read_text())) == 1
    assert (out / "unseen" / "images" / "000000" / "000004_query.png").exists()


@needs_gl
def test_preview_contact_sheet_and_templates(tmp_path):
    sheet = tmp_path / "sheet.png"
    assert (
        nope_main(
            [
                "preview",
                "--out",
                str(sheet),
                "--categories",
                "car,guitar",
                "--instances",
                "2",
                "--views",
                "2",
                "--image-size",
                "32",
            ]
        )
        == 0
    )
    img = cv2.imread(str(sheet))
    assert img.shape[0] == 2 * 32 + 2 and img.shape[1] > 4 * 32
    tpl = tmp_path / "templates.png"
    assert (
        nope_main(
            [
                "preview",
                "--templates",
                "--category",
                "chair",
                "--level",
                "0",
                "--image-size",
                "24",
                "--out",
                str(tpl),
                "--save-dir",
                str(tmp_path / "tpl"),
            ]
        )
        == 0
    )
    assert cv2.imread(str(tpl)) is not None
    assert len(list((tmp_path / "tpl").glob("template_*.png"))) == 25
    assert (tmp_path / "tpl" / "template_poses.npz").exists()


@needs_gl
def test_preview_of_a_generated_family_shows_the_objects_a_render_with_that_seed_holds(tmp_path):
    """`preview --source faced --seed 3` tiles the first training objects of `render --source
    faced --seed 3` (the family's pool is shuffled by the dataset seed), not the pool's first."""
    from nope_pl.render.dataset import render_dataset
    from nope_pl.render.preview import contact_sheet
    from nope_pl.render.procedural.composite import faced_object

    out = render_dataset(tmp_path / "ds", {"train": 2}, image_size=32, seed=3, workers=0, splits=["train"],
                         source="faced", train_categories="all", progress=False)
    seeds = [r["mesh_source"]["seed"] for r in json.loads((out / "train" / METADATA_NAME).read_text())]
    assert seeds != [0, 1]
    sheet = tmp_path / "faced.png"
    assert nope_main(["preview", "--source", "faced", "--seed", "3", "--instances", "2", "--views", "1",
                      "--image-size", "32", "--out", str(sheet)]) == 0
    expected = contact_sheet(None, 2, 1, 32, meshes={"faced": [faced_object(s) for s in seeds]})
    assert (cv2.imread(str(sheet))[..., ::-1] == expected).all()
