"""A tracked search that enlarges a code seen at a slant refines its corners enlarged.

The forward camera a few metres out sees the pad's top code nearly edge-on: 30-35 px wide,
8-10 px tall. Its corners refined in the frame (too thin for its edges to be fitted) put
the context check off; refined in the enlarged crop they pass it. Before, a tracked search
found it in 2 of these 24 views.
"""

from __future__ import annotations

import itertools

import numpy as np

import sim.render as scene
from vision.fiducials import FiducialSearch

TOP_CODE = 269


def test_a_slanted_top_code_is_found_by_the_enlarged_tracked_search() -> None:
    world = scene.build_world(scene.WorldConfig(), np.random.default_rng(0))
    assert world.config.box is not None
    pad_n, pad_e = world.config.box.center_north_m, world.config.box.center_east_m
    camera = scene.Camera(scene.CameraConfig(scene.FORWARD_MOUNT, scene.RealismConfig(), grey=True))
    search = FiducialSearch(world.layout)
    views = found = 0
    for dist, alt, dy in itertools.product((4.5, 5.0, 5.5, 6.0), (1.3, 1.5), (-0.3, 0.0, 0.3)):
        pose = scene.VehiclePose(pad_n - dist, pad_e + dy, -alt)
        frame = scene.render(camera, pose, world, 0.0, np.random.default_rng(0))
        quad = frame.truth.fiducials_px[TOP_CODE]
        lo, hi = quad.min(axis=0), quad.max(axis=0)
        side = float(np.mean(np.hypot(*(quad[[1, 2, 3, 0]] - quad).T)))
        assert hi[1] - lo[1] < 0.5 * (hi[0] - lo[0]), "the code must be seen at a slant"
        margin = 0.35 * (hi - lo) + 12.0  # as the tracker's ROI
        x0, y0 = np.floor(np.maximum(lo - margin, 0)).astype(int)
        x1, y1 = np.ceil(np.minimum(hi + margin + 1, [640, 360])).astype(int)
        scale = min(2.0, 40.0 / side)
        assert scale > 1.0
        obs = search.find(frame.image, (int(x0), int(y0), int(x1), int(y1)), scale, sized=True)
        views += 1
        found += any(o.marker_id == TOP_CODE for o in obs)
        for o in obs:
            if o.marker_id == TOP_CODE:  # and where it really is
                assert np.max(np.hypot(*(o.corners - quad).T)) < 1.5
    assert views == 24
    assert found >= 5, f"found in {found} of {views} views"
