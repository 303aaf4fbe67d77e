"""Camera models, default cameras and calibration files."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from vision.camera import (
    ARDRONE2_BOTTOM,
    ARDRONE2_FRONT,
    SITL_DOWNWARD,
    SITL_FORWARD,
    CalibrationError,
    CameraModel,
    read_calibration,
    write_calibration,
)


def test_sitl_cameras_have_the_specified_fields_of_view() -> None:
    assert (SITL_FORWARD.width_px, SITL_FORWARD.height_px) == (640, 360)
    assert SITL_FORWARD.diagonal_fov_deg == pytest.approx(92.0)
    assert (SITL_DOWNWARD.width_px, SITL_DOWNWARD.height_px) == (320, 240)
    assert SITL_DOWNWARD.diagonal_fov_deg == pytest.approx(64.0)
    assert (SITL_DOWNWARD.cx_px, SITL_DOWNWARD.cy_px) == (159.5, 119.5)
    assert not SITL_FORWARD.has_distortion


def test_ardrone_defaults_are_calibrated_lenses() -> None:
    for cam in (ARDRONE2_FRONT, ARDRONE2_BOTTOM):
        assert (cam.width_px, cam.height_px) == (640, 360)
        assert cam.has_distortion and len(cam.dist_coeffs) == 5
    assert ARDRONE2_FRONT.dist_coeffs[0] < -0.5  # a strongly barrel-distorted wide lens
    corners = ARDRONE2_FRONT.undistort_px(np.array([[-0.5, -0.5], [639.5, 359.5]]))
    rays = (corners - [ARDRONE2_FRONT.cx_px, ARDRONE2_FRONT.cy_px]) / [
        ARDRONE2_FRONT.fx_px,
        ARDRONE2_FRONT.fy_px,
    ]
    seen_deg = math.degrees(sum(math.atan(math.hypot(*r)) for r in rays))
    assert ARDRONE2_FRONT.diagonal_fov_deg < 70 < seen_deg  # the lens sees wider than K says


@pytest.mark.parametrize("suffix", [".yaml", ".yml", ".json", ".xml"])
def test_calibration_round_trip(tmp_path: Path, suffix: str) -> None:
    path = write_calibration(tmp_path / f"cam{suffix}", ARDRONE2_FRONT, reprojection_error_px=0.3)
    back = read_calibration(path)
    assert back.width_px == ARDRONE2_FRONT.width_px and back.height_px == ARDRONE2_FRONT.height_px
    assert np.allclose(back.matrix, ARDRONE2_FRONT.matrix, rtol=0, atol=1e-9)
    assert back.dist_coeffs == pytest.approx(ARDRONE2_FRONT.dist_coeffs, abs=1e-12)
    assert back.name == "ardrone2_front"


def test_json_is_opencv_filestorage_json(tmp_path: Path) -> None:
    text = write_calibration(tmp_path / "cam.json", SITL_FORWARD).read_text()
    assert '"type_id": "opencv-matrix"' in text and '"camera_matrix"' in text


def test_reads_ros_camera_info(tmp_path: Path) -> None:
    path = tmp_path / "ros.yaml"
    path.write_text(
        "image_width: 640\nimage_height: 360\ncamera_name: front\n"
        "camera_matrix:\n  rows: 3\n  cols: 3\n  data: [500, 0, 320, 0, 501, 180, 0, 0, 1]\n"
        "distortion_model: plumb_bob\n"
        "distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [-0.1, 0.01, 0, 0, 0]\n"
    )
    cam = read_calibration(path)
    assert (cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px) == (500, 501, 320, 180)
    assert cam.dist_coeffs == (-0.1, 0.01, 0.0, 0.0, 0.0)
    assert cam.name == "front"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("%YAML:1.0\n---\ncamera_matrix: [1, 2\n  foo: }", "not a valid OpenCV calibration"),
        ("", "not a valid OpenCV calibration"),
        ("image_width: 640\nimage_height: 360\n", "missing 'camera_matrix'"),
        (
            "image_width: 640\nimage_height: 360\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
            "  data: [1, 2, 3]\n",
            "holds 3 values",
        ),
        (
            "image_width: 640\nimage_height: 360\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
            "  data: [-5, 0, 320, 0, 500, 180, 0, 0, 1]\n",
            "fx_px must be a positive",
        ),
        ("image_height: 360\ncamera_matrix: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n", "image_width"),
    ],
)
def test_corrupt_files_fail_loudly(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(CalibrationError, match=message) as info:
        read_calibration(path)
    assert str(path) in str(info.value)


def test_binary_garbage_and_missing_files_fail_loudly(tmp_path: Path) -> None:
    garbage = tmp_path / "garbage.json"
    garbage.write_bytes(bytes(range(256)))
    with pytest.raises(CalibrationError, match=r"garbage\.json"):
        read_calibration(garbage)
    with pytest.raises(CalibrationError, match="no such calibration file"):
        read_calibration(tmp_path / "absent.yaml")
    with pytest.raises(CalibrationError, match="must end in"):
        read_calibration(tmp_path / "cam.txt")


def test_camera_validation_says_what_is_wrong() -> None:
    with pytest.raises(ValueError, match="positive"):
        CameraModel(0, 10, 1.0, 1.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="fy_px"):
        CameraModel(10, 10, 1.0, math.nan, 0.0, 0.0)
    with pytest.raises(ValueError, match="dist_coeffs"):
        CameraModel(10, 10, 1.0, 1.0, 0.0, 0.0, (0.1, 0.2, 0.3))
    with pytest.raises(ValueError, match="diagonal_fov_deg"):
        CameraModel.from_diagonal_fov(10, 10, 180.0)


def test_scaling_keeps_the_field_of_view_and_centre() -> None:
    half = SITL_FORWARD.scaled_to(320, 180)
    assert half.diagonal_fov_deg == pytest.approx(SITL_FORWARD.diagonal_fov_deg)
    assert (half.cx_px, half.cy_px) == pytest.approx((159.5, 89.5))
    with pytest.raises(ValueError, match="aspect ratio"):
        SITL_FORWARD.scaled_to(320, 240)


def test_undistort_and_distort_are_inverse() -> None:
    rng = np.random.default_rng(4)  # seed fixed
    pts = rng.uniform([80, 60], [560, 300], (50, 2))
    ideal = ARDRONE2_FRONT.undistort_px(pts)
    assert np.abs(ARDRONE2_FRONT.distort_px(ideal) - pts).max() < 1e-6
    assert np.array_equal(SITL_FORWARD.undistort_px(pts), pts)


def test_the_matrix_and_distortion_are_built_once_and_read_only() -> None:
    model = CameraModel.from_diagonal_fov(320, 240, 64.0, "cached")
    assert model.matrix is model.matrix and model.distortion is model.distortion
    with pytest.raises(ValueError, match="read-only"):
        model.matrix[0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        model.distortion[0, 0] = 1.0
    scaled = model.scaled_to(640, 480)
    assert scaled.matrix[0, 0] == pytest.approx(2.0 * model.matrix[0, 0])
    assert model == CameraModel.from_diagonal_fov(320, 240, 64.0, "cached")  # fields only
