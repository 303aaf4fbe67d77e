"""Tests for control.fuzzy_control and control.near_far."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from control.fuzzy import RuleBase, fit_fuzzy_histogram, sugeno
from control.fuzzy_control import (
    AltitudeConfig,
    AltitudeModeConfig,
    Partition,
    SpeedConfig,
    altitude_climb,
    altitude_consequents,
    altitude_mode_climb,
    altitude_rule_base,
    speed_consequents,
    speed_m_s,
    speed_rule_base,
)
from control.near_far import (
    DEFAULT_NEAR_FAR_PROBS,
    NearFarClassifier,
    NearFarConfig,
    NearFarModel,
    fit_near_far,
    synthetic_near_far_samples,
)

SEED = 5
finite = st.floats(-10.0, 10.0)


@given(st.floats(allow_nan=False))
def test_partition_weights_match_the_reference_sets(x: float) -> None:
    part = Partition((-1.0, 0.0, 0.5, 2.0))
    dense = np.zeros(part.n)
    for i, w in part.weights(x):
        dense[i] = w
    ref = np.array([float(mf(x)) for mf in part.sets()])
    assert dense == pytest.approx(ref, abs=1e-12)
    assert dense.sum() == pytest.approx(1.0)


def test_partition_nan_and_validation() -> None:
    assert Partition((0.0, 1.0)).weights(math.nan) == ()
    with pytest.raises(ValueError, match="strictly increasing"):
        Partition((0.0, 0.0, 1.0))


@given(st.floats(0.0, 2.0), st.floats(0.0, 1.0))
def test_speed_fast_path_equals_sugeno(err: float, p: float) -> None:
    cfg = SpeedConfig()
    ref = sugeno(speed_rule_base(cfg), speed_consequents(cfg), np.array([err, p]))
    assert speed_m_s(cfg, err, p) == pytest.approx(float(ref), abs=1e-12)


def test_speed_is_slower_near_and_at_small_error() -> None:
    cfg = SpeedConfig()
    assert speed_m_s(cfg, 0.0, 0.0) == 0.0
    assert speed_m_s(cfg, 0.8, 0.0) > speed_m_s(cfg, 0.8, 1.0) > 0.0
    assert speed_m_s(cfg, 0.2, 0.0) < speed_m_s(cfg, 0.5, 0.0) < speed_m_s(cfg, 1.0, 0.0)
    assert speed_m_s(cfg, math.nan, 0.0) == 0.0
    with pytest.raises(ValueError, match="3x2"):
        SpeedConfig(speeds_m_s=((0.0, 0.0),))


@given(finite, st.floats(-2.0, 2.0))
def test_altitude_fast_path_equals_sugeno(alt: float, climb: float) -> None:
    mode = AltitudeModeConfig(1.5)
    ref = sugeno(altitude_rule_base(mode), altitude_consequents(mode), np.array([1.5 - alt, climb]))
    assert altitude_mode_climb(mode, alt, climb) == pytest.approx(float(ref), abs=1e-12)


def test_altitude_modes_and_blend() -> None:
    cfg = AltitudeConfig()
    assert altitude_mode_climb(cfg.cruise, 0.5, 0.0) == pytest.approx(0.6)  # far below: PL
    assert altitude_mode_climb(cfg.cruise, 1.5, 0.0) == 0.0
    assert altitude_mode_climb(cfg.cruise, 2.5, 0.0) == pytest.approx(-0.5)
    # damping: already climbing fast towards the target -> less climb
    assert altitude_mode_climb(cfg.cruise, 1.3, 0.4) < altitude_mode_climb(cfg.cruise, 1.3, 0.0)
    # the descent mode is gentler than the cruise mode
    assert abs(altitude_mode_climb(cfg.descent, 1.0, 0.0)) < abs(
        altitude_mode_climb(cfg.cruise, 2.5, 0.0)
    )
    half = altitude_climb(((cfg.cruise, 0.5), (cfg.final, 0.5)), 1.25, 0.0)
    assert half == pytest.approx(0.0, abs=1e-12)  # halfway between 1.0 and 1.5
    assert altitude_mode_climb(cfg.cruise, math.nan, 0.0) == 0.0
    assert altitude_climb(((cfg.cruise, 0.0),), 1.0, 0.0) == 0.0
    with pytest.raises(ValueError, match="increasing"):
        AltitudeModeConfig(1.0, levels_m_s=(0.5, 0.0, 0.0, 0.0, 0.0))


@given(finite, st.floats(-3, 3))
def test_altitude_output_within_levels(alt: float, climb: float) -> None:
    mode = AltitudeConfig().cruise
    out = altitude_mode_climb(mode, alt, climb)
    assert min(mode.levels_m_s) - 1e-12 <= out <= max(mode.levels_m_s) + 1e-12


def test_default_probabilities_are_the_documented_fit() -> None:
    areas, labels = synthetic_near_far_samples(np.random.default_rng(0), 4000)
    model = fit_near_far(areas, labels)
    assert model.p_near_per_set == pytest.approx(DEFAULT_NEAR_FAR_PROBS, abs=1e-6)


def test_fit_is_the_fuzzy_histogram() -> None:
    rng = np.random.default_rng(SEED)
    print("seed", SEED)
    areas, labels = synthetic_near_far_samples(rng, 500)
    model = fit_near_far(areas, labels, prior_count=0.5)
    rules = RuleBase((model.partition.sets(),))
    ref = fit_fuzzy_histogram(rules, np.sqrt(areas)[:, None], labels, 2, 0.5)
    assert model.p_near_per_set == pytest.approx(tuple(ref.probs[:, 1]))
    x = 0.013
    dist = model.rule_base().distribution(np.array([math.sqrt(x)]))
    assert model.p_near(x) == pytest.approx(float(dist[1]))


def test_classifier_separates_near_and_far() -> None:
    rng = np.random.default_rng(SEED + 1)
    areas, labels = synthetic_near_far_samples(rng, 3000)
    model = NearFarModel()
    predicted = np.array([model.p_near(a) > 0.5 for a in areas])
    accuracy = float(np.mean(predicted == labels.astype(bool)))
    assert accuracy > 0.93


def test_fit_validation_and_bad_areas() -> None:
    with pytest.raises(ValueError, match="one label per area"):
        fit_near_far([0.1, 0.2], [1])
    with pytest.raises(ValueError, match="0 \\(far\\) or 1"):
        fit_near_far([0.1], [2])
    with pytest.raises(ValueError, match="at least one finite"):
        fit_near_far([math.nan], [1])
    m = fit_near_far([0.04, math.nan, -1.0, 0.0001], [1, 1, 1, 0])
    assert m.p_near(0.04) > m.p_near(0.0001)
    assert math.isnan(NearFarModel().p_near(-0.1))


def test_hysteresis_smoothing_and_runs() -> None:
    clf = NearFarClassifier(NearFarConfig(smoothing_tau_s=0.2))
    near_area, far_area = 0.04, 0.0004  # sqrt 0.2 and 0.02
    t = 0.0
    for _ in range(3):
        clf.update(far_area, t)
        t += 1 / 30
    assert not clf.near and clf.near_run == 0
    states = []
    for _ in range(30):
        states.append(clf.update(near_area, t))
        t += 1 / 30
    first = states.index(True)
    assert first > 2  # smoothing delays the decision
    assert clf.near_run == 30 - first
    # a single far (noisy) frame does not flip it back
    assert clf.update(far_area, t)
    assert clf.update(math.nan, t + 0.03)  # bad frames are ignored
    for _ in range(30):
        t += 1 / 30
        clf.update(far_area, t)
    assert not clf.near and clf.near_run == 0
    with pytest.raises(ValueError, match="hysteresis"):
        NearFarConfig(near_on=0.3, near_off=0.5)
