"""The SITL's scene renderer behind vision.evalset's FrameRenderer port: the port's own
conformance check, and frames whose pad the real detector finds where the truth says."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.render.evalset_renderer import SitlEvalRenderer
from vision.detect import PadDetector
from vision.evalset import FrameSpec, SynthRenderer, check_renderer, eval_specs
from vision.marker import helipad_layout

SEED = 11  # eval_specs(…, SEED): the frames drawn here


@pytest.fixture(scope="module")
def renderer() -> SitlEvalRenderer:
    return SitlEvalRenderer()


@pytest.fixture(scope="module")
def specs() -> list[FrameSpec]:
    return eval_specs(100, SEED)


def test_the_sitl_renderer_passes_the_port_check(
    renderer: SitlEvalRenderer, specs: list[FrameSpec]
) -> None:
    check_renderer(renderer, specs[:24])  # downward, forward and no-pad frames


def test_its_layout_is_the_markers_own(renderer: SitlEvalRenderer) -> None:
    nominal = helipad_layout()
    for fid in nominal.fiducials:  # the box is the pad's size, its walls the layout's height
        ours = renderer.layout.by_id[fid.marker_id]
        assert ours.centre_m == pytest.approx(fid.centre_m)
        assert ours.side_m == pytest.approx(fid.side_m)


def test_the_detector_finds_the_pad_where_the_truth_has_it(
    renderer: SitlEvalRenderer, specs: list[FrameSpec]
) -> None:
    synth = SynthRenderer()
    errors, both = [], 0
    for spec in specs:
        if spec.pose is None:
            continue
        frame = renderer.render(spec)
        det = PadDetector(renderer.layout, spec.camera).detect(frame.image)
        truth = frame.truth
        # the same pose gives the same truth as the plane-homography renderer's
        assert truth.centre_px == synth.render(spec).truth.centre_px
        if truth.pad_px_across >= 40 and truth.readable_px >= 32 and truth.centre_px:
            assert det is not None, f"frame {spec.index}: pad {truth.pad_px_across:.0f} px missed"
            errors.append(math.dist(det.center_px, truth.centre_px))
            both += 1
    assert both >= 12
    assert float(np.median(errors)) <= 0.5 and max(errors) <= 3.0, errors


def test_no_pad_frames_show_decoys_and_no_pad(
    renderer: SitlEvalRenderer, specs: list[FrameSpec]
) -> None:
    empty = [s for s in specs if s.pose is None]
    for spec in empty:
        frame = renderer.render(spec)
        assert not frame.truth.pad
        assert PadDetector(renderer.layout, spec.camera).detect(frame.image) is None
        grey = frame.image.mean(axis=2)
        assert grey.max() - grey.min() > 50  # dark decoys on a lighter floor, in any light
