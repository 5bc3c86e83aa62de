"""One reference against a folder of images or a video: the bank once, one record per frame."""

from __future__ import annotations

import json
import shutil

import cv2
import numpy as np
import pytest

from nope_pl.inference.cli import main


def _folder_of_views(tiny_dataset, tmp_path):
    folder = tmp_path / "frames"
    folder.mkdir()
    views = tiny_dataset / "unseen" / "images" / "000000"
    for v in range(4):
        shutil.copy(views / f"{v:06d}_query.png", folder / f"frame_{v:03d}.png")
    (folder / "notes.txt").write_text("not an image: skipped")
    return folder, str(views / "000000_ref.png")


def test_a_folder_of_queries_gives_one_record_per_frame(tiny_ckpt, tiny_dataset, tmp_path, capsys):
    folder, ref = _folder_of_views(tiny_dataset, tmp_path)
    out = tmp_path / "out"
    assert main(["--ckpt", str(tiny_ckpt), "--ref", ref, "--query-dir", str(folder),
                 "--level", "0", "--out", str(out)]) == 0
    records = [json.loads(line) for line in (out / "frames.jsonl").read_text().splitlines()]
    assert [r["frame"] for r in records] == [0, 1, 2, 3]
    assert records[2]["source"].endswith("frame_002.png") and 0 <= records[0]["angle_deg"] <= 180
    assert all(r["confidence"] >= 0 for r in records)  # the top-1's gap to its best alternative
    lines = (out / "frames.csv").read_text().splitlines()
    assert len(lines) == 5 and lines[0].split(",")[5] == "confidence"
    summary = json.loads((out / "sequence.json").read_text())
    assert summary["frames"] == 4 and summary["fps"] > 0 and summary["bank_s"] > 0
    assert (out / "rotation.png").stat().st_size > 5_000
    assert "frames/s" in capsys.readouterr().out


def test_a_video_is_read_frame_by_frame(tiny_ckpt, tiny_dataset, tmp_path):
    video = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (32, 32))
    for i in range(6):
        frame = np.zeros((32, 32, 3), np.uint8)
        cv2.circle(frame, (10 + 2 * i, 16), 6, (40, 160, 220), -1)
        writer.write(frame)
    writer.release()
    ref = str(tiny_dataset / "unseen" / "images" / "000000" / "000000_ref.png")
    out = tmp_path / "out"
    assert main(["--ckpt", str(tiny_ckpt), "--ref", ref, "--query-video", str(video),
                 "--every", "2", "--level", "0", "--out", str(out)]) == 0
    records = [json.loads(line) for line in (out / "frames.jsonl").read_text().splitlines()]
    assert [r["frame"] for r in records] == [0, 2, 4]
    assert records[1]["time_s"] == pytest.approx(0.2)


@pytest.mark.parametrize("case", ["missing_video", "not_a_video", "empty_dir", "with_query"])
def test_sequence_input_errors(tiny_ckpt, tiny_dataset, tmp_path, capsys, case):
    ref = str(tiny_dataset / "unseen" / "images" / "000000" / "000000_ref.png")
    argv = ["--ckpt", str(tiny_ckpt), "--ref", ref, "--out", str(tmp_path / "o"), "--level", "0"]
    if case == "missing_video":
        argv += ["--query-video", str(tmp_path / "none.mp4")]
        expected = "--query-video .*none.mp4: file not found"
    elif case == "not_a_video":
        (tmp_path / "x.mp4").write_text("text")
        argv += ["--query-video", str(tmp_path / "x.mp4")]
        expected = "--query-video .*x.mp4: (OpenCV cannot open it|no frame could be read)"
    elif case == "empty_dir":
        (tmp_path / "empty").mkdir()
        argv += ["--query-dir", str(tmp_path / "empty")]
        expected = "--query-dir .*empty: no image files"
    else:
        argv += ["--query-dir", str(tmp_path), "--query", ref]
        expected = "replace --query"
    assert main(argv) == 2
    import re

    assert re.search(expected, capsys.readouterr().err)
