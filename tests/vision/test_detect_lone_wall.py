"""A wall fiducial seen alone places the pad only when it is big, not too foreshortened and
wholly inside the image (real OpenCV, a frame the closed loop rendered).

The frame is the forward camera at take-off, on the floor 5 m from the box: the west wall's
code 571 is 8.5 px wide and 16 px tall. Alone, it put the pad centre 38 px (1.1 pad widths)
right of where the renderer drew it, so it was counted as a false detection.
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from vision.camera import SITL_FORWARD
from vision.detect import DetectorConfig, PadDetector
from vision.fiducials import FiducialObservation
from vision.marker import default_box_layout

FRAME = Path(__file__).parents[1] / "fixtures" / "frames" / "forward_lone_wall_oblique.png"
TRUE_CENTRE_PX = (607.1, 132.3)  # the renderer's ground truth for this frame
# the code the detector decodes there, as it decodes it (ArUco corner order)
WALL_571 = ((621.75, 133.75), (630.25, 133.75), (627.77, 149.88), (620.63, 149.80))
LAYOUT = default_box_layout()
RULES_OFF = DetectorConfig(min_lone_wall_px=0.0, max_lone_wall_aspect=1e6)


@pytest.fixture(scope="module")
def frame() -> np.ndarray:
    image = cv2.imread(str(FRAME), cv2.IMREAD_GRAYSCALE)
    assert image is not None, FRAME
    return image


def test_the_oblique_lone_wall_code_is_not_a_detection(frame: np.ndarray) -> None:
    assert PadDetector(LAYOUT, SITL_FORWARD).detect(frame) is None


def test_without_the_rules_it_would_place_the_pad_a_pad_width_off(frame: np.ndarray) -> None:
    det = PadDetector(LAYOUT, SITL_FORWARD, RULES_OFF).detect(frame)
    assert det is not None and det.ids == (571,) and det.faces == ("west",)
    assert math.dist(det.center_px, TRUE_CENTRE_PX) > 30.0


def _wall(scale: float, shift: tuple[float, float] = (0.0, 0.0), stretch: float = 1.0) -> list:
    """Code 571 as decoded, scaled about its centre (x stretched by ``stretch`` more) and
    moved by ``shift`` pixels."""
    quad = np.array(WALL_571)
    centre = quad.mean(axis=0)
    quad = centre + (quad - centre) * scale * np.array([stretch, 1.0]) + np.array(shift)
    return [FiducialObservation(571, "west", tuple(map(tuple, quad.tolist())), 1.0)]


@pytest.mark.parametrize(
    ("why", "scale", "shift", "stretch", "accepted"),
    [
        ("big, square enough, inside", 3.0, (-200.0, 40.0), 1.0, True),
        ("too narrow: its shortest side is 8.5 px", 1.0, (-200.0, 40.0), 1.0, False),
        ("5:1, 19 px wide: a wall seen from above", 6.0, (-200.0, 40.0), 0.45, True),
        ("foreshortened beyond 6:1 (7.5:1), 13 px wide", 6.0, (-200.0, 40.0), 0.3, False),
        ("2 px from the right border", 3.0, (-3.0, 40.0), 1.0, False),
        ("3 px from the top border", 3.0, (-200.0, -115.0), 1.0, False),
    ],
)
def test_the_lone_wall_rules(
    frame: np.ndarray,
    why: str,
    scale: float,
    shift: tuple[float, float],
    stretch: float,
    accepted: bool,
) -> None:
    (observation,) = _wall(scale, shift, stretch)
    h, w = frame.shape
    assert PadDetector(LAYOUT, SITL_FORWARD)._lone_wall_ok(observation, w, h) == accepted, why


def test_a_lone_wall_code_that_passes_is_placed(frame: np.ndarray) -> None:
    det = PadDetector(LAYOUT, SITL_FORWARD)._estimate(frame, _wall(3.0, (-200.0, 40.0)))
    assert det is not None and det.ids == (571,)


@pytest.mark.parametrize("aspect", [0.99, 0.0, -1.0])
def test_a_lone_wall_aspect_below_one_is_refused(aspect: float) -> None:
    with pytest.raises(ValueError, match="max_lone_wall_aspect"):
        DetectorConfig(max_lone_wall_aspect=aspect)
