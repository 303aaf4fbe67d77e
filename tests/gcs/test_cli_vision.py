"""The real ``helipad marker``, ``detect``, ``calibrate`` and ``vision eval`` in a subprocess."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from gcs.config import MarkerSection
from vision.boards import render_board_views
from vision.calibrate import BoardSpec
from vision.camera import (
    SITL_DOWNWARD,
    SITL_FORWARD,
    CameraModel,
    read_calibration,
    write_calibration,
)
from vision.marker import helipad_layout, read_png_dpi
from vision.synth import Appearance, Truth, downward_pose, render_pad

LAYOUT = helipad_layout()
# the marker those frames show, told to detect (its default is the configured marker)
PRINTED = ("--size-m", f"{LAYOUT.size_m:g}", "--wall-height-m", f"{LAYOUT.wall_height_m:g}")
FIELDS = ("found", "center_px", "corners_px", "ids", "area_px", "offset", "confidence")


def helipad(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "gcs.cli", *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd,
    )


def one_line_error(out: subprocess.CompletedProcess[str], *words: str) -> None:
    assert out.returncode == 2, out.stdout + out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("helipad"), out.stderr
    for word in words:
        assert word in lines[0], lines[0]


def rendered(tmp_path: Path, name: str, height_m: float, seed: int) -> tuple[Path, Truth]:
    pose = downward_pose(height_m, (0.1, -0.05), yaw_deg=30.0, tilt_deg=6.0)
    look = Appearance(texture=30.0, noise_std=1.5, blur_sigma_px=0.5)
    frame, truth = render_pad(LAYOUT, SITL_DOWNWARD, pose, look, np.random.default_rng(seed))
    path = tmp_path / name
    assert cv2.imwrite(str(path), frame)
    return path, truth


def test_help_lists_the_vision_commands() -> None:
    top = helipad("--help")
    assert top.returncode == 0
    for name in ("marker", "detect", "calibrate", "vision"):
        assert name in top.stdout
    assert "eval" in helipad("vision", "--help").stdout


def test_marker_png_and_pdf_at_true_scale(tmp_path: Path) -> None:
    out = helipad("marker", "--size-m", "0.5", "--dpi", "100", "--out", "pad.png", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "pad.png" in out.stdout
    png = tmp_path / "pad.png"
    dpi = read_png_dpi(png)
    assert dpi is not None and dpi[0] == pytest.approx(100.0, abs=0.01)
    image = cv2.imread(str(png), cv2.IMREAD_GRAYSCALE)
    assert image.shape == (round(0.5 / 0.0254 * 100),) * 2
    wall = helipad("marker", "--face", "east", "--dpi", "72", "--out", str(tmp_path / "e.pdf"))
    assert wall.returncode == 0, wall.stderr
    pdf = (tmp_path / "e.pdf").read_bytes()
    assert pdf.startswith(b"%PDF") and b"dpi=72" in pdf and b"face east" in pdf
    box = re.search(rb"/MediaBox \[0 0 ([\d.]+) ([\d.]+)\]", pdf)
    assert box is not None  # PDF points: 1/72 inch, so the page is the face's true size
    # by default the config's marker (the one the daemon and the SITL look for)
    marker = MarkerSection()
    assert float(box.group(1)) / 72 * 0.0254 == pytest.approx(marker.pad_size_m, abs=0.002)
    assert float(box.group(2)) / 72 * 0.0254 == pytest.approx(marker.wall_height_m, abs=0.002)


def test_the_default_marker_is_the_configured_one(tmp_path: Path) -> None:
    """What helipad marker prints by default is what the daemon looks for, and a config
    file that says otherwise changes both."""
    top = helipad("marker", "--dpi", "20", cwd=tmp_path)
    assert top.returncode == 0, top.stderr
    size = MarkerSection().pad_size_m
    assert f"top face of a {size:g} m pad" in top.stdout
    assert (tmp_path / f"helipad-marker-top-{size:g}m.png").exists()
    cfg = tmp_path / "helipad.toml"
    cfg.write_text("[marker]\npad_size_m = 0.7\nwall_height_m = 0.2\n")
    wall = helipad("marker", "--config", str(cfg), "--face", "west", "--dpi", "20", cwd=tmp_path)
    assert wall.returncode == 0, wall.stderr
    assert "west face of a 0.7 m pad, 0.7 x 0.2 m" in wall.stdout
    scaled = helipad("marker", "--size-m", "1", "--face", "west", "--dpi", "20", cwd=tmp_path)
    assert scaled.returncode == 0, scaled.stderr  # the configured box's proportions
    ratio = MarkerSection().wall_height_m / MarkerSection().pad_size_m
    assert f"west face of a 1 m pad, 1 x {ratio:g} m" in scaled.stdout


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--out", "pad.svg"], [".png or .pdf"]),
        (["--dpi", "5000"], ["--dpi"]),
        (["--size-m", "-1"], ["--size-m"]),
        (["--size-m", "10", "--dpi", "2400"], ["lower --dpi"]),
        (["--face", "roof"], ["--face"]),
    ],
)
def test_marker_refuses_bad_values(tmp_path: Path, args: list[str], words: list[str]) -> None:
    one_line_error(helipad("marker", *args, cwd=tmp_path), *words)
    assert list(tmp_path.iterdir()) == []


def test_detect_images_json_pose_and_annotations(tmp_path: Path) -> None:
    near, truth_near = rendered(tmp_path, "near.png", 1.5, seed=1)
    far, truth_far = rendered(tmp_path, "far.jpg", 5.0, seed=2)
    empty = tmp_path / "empty.png"
    cv2.imwrite(str(empty), np.full((240, 320, 3), 90, np.uint8))
    camera = write_calibration(tmp_path / "cam.yaml", SITL_DOWNWARD)
    ann = tmp_path / "ann"
    out = helipad(
        "detect", str(near), str(far), str(empty), "--camera", str(camera), *PRINTED,
        "--json", "--annotate", str(ann),
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    records = [json.loads(line) for line in out.stdout.splitlines()]
    assert [r["source"] for r in records] == [str(near), str(far), str(empty)]
    for record, truth in ((records[0], truth_near), (records[1], truth_far)):
        assert all(key in record for key in FIELDS) and record["found"]
        assert truth.centre_px is not None
        assert math.dist(record["center_px"], truth.centre_px) <= (
            1.0 if record is records[0] else 2.0
        )
        assert len(record["corners_px"]) == 4 and set(record["ids"]) <= {269, 45, 228}
        assert all(-1 <= v <= 1 for v in record["offset"]) and 0 < record["confidence"] <= 1
        assert set(record["pose"]) >= {"rvec", "tvec", "distance_m"}
    assert records[0]["pose"]["distance_m"] < records[1]["pose"]["distance_m"]
    assert records[2] == {"source": str(empty), "frame": 0, "found": False}
    assert sorted(p.name for p in ann.iterdir()) == ["empty.png", "far.png", "near.png"]
    drawn = cv2.imread(str(ann / "near.png"))
    assert drawn.shape == (240, 320, 3) and not np.array_equal(drawn, cv2.imread(str(near)))
    plain = helipad("detect", str(near), "--json", *PRINTED)  # no intrinsics, no pose
    record = json.loads(plain.stdout)
    assert record["found"] and "pose" not in record
    text = helipad("detect", str(near), str(empty))
    assert text.returncode == 0 and "near.png #0: pad at" in text.stdout and "no pad" in text.stdout


def test_detect_tracks_through_a_video(tmp_path: Path) -> None:
    video = tmp_path / "descent.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (320, 240))
    assert writer.isOpened()
    rng = np.random.default_rng(7)  # seed fixed
    truths = []
    for i in range(12):
        pose = downward_pose(4.0 - 0.25 * i, (0.02 * i, 0.01 * i), yaw_deg=3.0 * i, tilt_deg=4.0)
        frame, truth = render_pad(LAYOUT, SITL_DOWNWARD, pose, Appearance(noise_std=1.0), rng)
        writer.write(frame)
        truths.append(truth)
    writer.release()
    ann = tmp_path / "frames"
    out = helipad("detect", str(video), "--json", "--annotate", str(ann))
    assert out.returncode == 0, out.stderr
    records = [json.loads(line) for line in out.stdout.splitlines()]
    assert [r["frame"] for r in records] == list(range(12))
    assert all(r["found"] for r in records)
    errors = [math.dist(r["center_px"], t.centre_px) for r, t in zip(records, truths, strict=True)]
    assert max(errors) <= 2.0, errors  # MJPG compression costs a little accuracy
    assert len(list(ann.glob("descent-*.png"))) == 12


def test_detect_fails_in_one_line_and_writes_nothing(tmp_path: Path) -> None:
    good, _ = rendered(tmp_path, "good.png", 2.0, seed=3)
    corrupt = tmp_path / "corrupt.png"
    corrupt.write_bytes(good.read_bytes()[:200])
    ann = tmp_path / "ann"
    out = helipad("detect", str(good), str(corrupt), "--annotate", str(ann))
    one_line_error(out, "corrupt.png", "not a readable image")
    assert out.stdout == "" and not ann.exists()
    one_line_error(helipad("detect", str(tmp_path / "missing.png")), "missing.png", "no such file")
    garbage = tmp_path / "clip.avi"
    garbage.write_bytes(b"RIFF" + bytes(200))
    one_line_error(helipad("detect", str(garbage)), "clip.avi", "not a readable video")
    broken = tmp_path / "cam.yaml"
    broken.write_text("%YAML:1.0\n---\nimage_width: 320\ncamera_matrix: [1, 2\n")
    one_line_error(helipad("detect", str(good), "--camera", str(broken)), "cam.yaml")
    incomplete = tmp_path / "cam.json"
    incomplete.write_text('{"image_width": 320}')
    one_line_error(helipad("detect", str(good), "--camera", str(incomplete)), "image_height")
    other = write_calibration(tmp_path / "forward.yaml", SITL_FORWARD)  # 640x360: 16:9
    one_line_error(helipad("detect", str(good), "--camera", str(other)), "aspect ratio")


def test_calibrate_recovers_focal_length(tmp_path: Path) -> None:
    board = BoardSpec("chessboard", 7, 10, 0.025)
    camera = CameraModel(640, 480, 520.0, 522.0, 319.5, 241.0)
    paths = []
    for i, view in enumerate(render_board_views(board, camera, 8, np.random.default_rng(3))):
        paths.append(str(tmp_path / f"view{i}.png"))
        cv2.imwrite(paths[-1], view)
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((480, 640), 128, np.uint8))
    out = helipad(
        "calibrate", *paths, str(blank), "--board", "chessboard",
        "--rows", "7", "--cols", "10", "--square-m", "0.025", "--out", str(tmp_path / "cam.yaml"),
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert re.search(r"RMS reprojection error \d+\.\d+ px over 8 of 9 images", out.stdout)
    assert "blank.png" in out.stdout
    found = read_calibration(tmp_path / "cam.yaml")
    assert found.fx_px == pytest.approx(520.0, rel=0.02)  # rendered with fx 520, fy 522
    assert found.fy_px == pytest.approx(522.0, rel=0.02)
    as_json = helipad(
        "calibrate", *paths, "--board", "chessboard", "--json", "--out", str(tmp_path / "c.json")
    )
    result = json.loads(as_json.stdout)
    assert result["images_used"] == 8 and result["rms_reprojection_error_px"] < 0.5
    assert read_calibration(tmp_path / "c.json").fx_px == pytest.approx(found.fx_px)


def test_calibrate_without_a_board_fails_in_one_line(tmp_path: Path) -> None:
    blanks = []
    for i in range(3):
        blanks.append(str(tmp_path / f"blank{i}.png"))
        cv2.imwrite(blanks[-1], np.full((480, 640), 100 + 20 * i, np.uint8))
    out = helipad("calibrate", *blanks, "--board", "chessboard", cwd=tmp_path)
    one_line_error(out, "no 10x7-square chessboard")
    assert not (tmp_path / "camera.yaml").exists()
    one_line_error(helipad("calibrate", blanks[0], "--board", "charuco", cwd=tmp_path), "ChArUco")
    one_line_error(helipad("calibrate", blanks[0], "--board", "chessboard", "--out", "c.txt"))


@pytest.mark.parametrize("renderer", ["sitl", "synth"])
def test_vision_eval_json_on_a_few_frames(tmp_path: Path, renderer: str) -> None:
    out = helipad(
        "vision", "eval", "--frames", "40", "--seed", "3", "--json", "--out", "ev",
        "--renderer", renderer, cwd=tmp_path,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    record = json.loads(out.stdout)
    assert record["frames"] == 40 and record["seed"] == 3 and record["renderer"] == renderer
    overall = record["overall"]
    assert overall["frames"] == 40 and overall["no_pad_frames"] == 10
    assert set(record["met"]) == {
        "detection_rate",
        "false_positives",
        "centre_median_px",
        "centre_p95_px",
        "pose_median_fraction",
    }
    assert json.loads((tmp_path / "ev" / "metrics.json").read_text())["overall"] == overall
    lines = (tmp_path / "ev" / "frames.jsonl").read_text().splitlines()
    assert len(lines) == 40 and json.loads(lines[0])["index"] == 0
