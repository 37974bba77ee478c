"""The arm: de Leva scaling against hand-computed values, structure, mirroring."""

from __future__ import annotations

import math

import pytest

from armrobot.errors import DescriptionError
from armrobot.models import mirror, model
from armrobot.models.arms.anthropometry import Subject, segment
from armrobot.models.arms.mobl_arms import build
from armrobot.plant.audit import audit


def test_study_subject_segments_by_hand():
    # male, 1.82 m, 82 kg; de Leva (1996) Table 4, males: reference stature 1.741 m
    s = Subject("male", 1.82, 82.0)
    ua = segment(s, "upper_arm")
    assert ua.length == pytest.approx(0.2817 * 1.82 / 1.741)            # 0.29448 m
    assert ua.mass == pytest.approx(0.0271 * 82.0)                       # 2.2222 kg
    assert ua.com == pytest.approx(0.5772 * 0.2817 * 1.82 / 1.741)
    assert ua.inertia[1] == pytest.approx(2.2222 * (0.269 * 0.294482) ** 2, rel=1e-4)  # transverse, 0.013918
    fa = segment(s, "forearm")
    assert (fa.length, fa.mass) == pytest.approx((0.28110, 1.3284), rel=1e-4)
    assert fa.inertia[2] == pytest.approx(1.3284 * (0.121 * 0.28110) ** 2, rel=1e-4)   # longitudinal
    hand = segment(s, "hand")
    assert (hand.length, hand.mass, hand.com) == pytest.approx((0.090110, 0.5002, 0.071187), rel=1e-4)


def test_second_subject_female_scales_as_the_table_says():
    s = Subject("female", 1.60, 55.0)
    ua, fa = segment(s, "upper_arm"), segment(s, "forearm")
    k = 1.60 / 1.735
    assert ua.length == pytest.approx(0.2751 * k) and ua.mass == pytest.approx(0.0255 * 55.0)
    assert ua.inertia[0] == pytest.approx(0.0255 * 55.0 * (0.278 * 0.2751 * k) ** 2)
    assert fa.com == pytest.approx(0.4559 * 0.2643 * k)
    # doubling the mass doubles masses and inertias, lengths stay
    heavy = segment(Subject("female", 1.60, 110.0), "upper_arm")
    assert heavy.length == ua.length and heavy.mass == pytest.approx(2 * ua.mass)
    assert heavy.inertia == pytest.approx(tuple(2 * i for i in ua.inertia))


def test_measured_length_overrides_the_scaled_one():
    s = Subject("male", 1.82, 82.0, (("forearm", 0.30),))
    fa = segment(s, "forearm")
    assert fa.length == 0.30 and fa.com == pytest.approx(0.4574 * 0.30)
    assert fa.inertia[1] == pytest.approx(0.0162 * 82 * (0.265 * 0.30) ** 2)
    arm = build(s)
    assert arm.body("radius").frames["wrist"].position[1] == pytest.approx(-0.30)


def test_subject_errors():
    with pytest.raises(DescriptionError, match="sex"):
        Subject("robot")
    with pytest.raises(DescriptionError, match="height"):
        Subject("male", -1.0)
    with pytest.raises(DescriptionError, match="unknown segment 'wing'"):
        Subject("male", 1.8, 80, (("wing", 0.3),))


def test_arm_structure_and_dof():
    arm = build()
    assert [c.name for c in arm.coordinates] == ["elv_angle", "shoulder_elv", "shoulder_rot", "elbow_flexion",
                                                 "pro_sup", "deviation", "flexion"]
    result = audit(arm)
    assert (result.grubler.dof, result.numerical_dof, result.redundant) == (7, 7, 0)
    assert model("arm", "left").side == "left" and mirror(mirror(arm)) == arm


def test_passive_moments_are_off_by_default_and_published_form_when_on():
    assert build().passive_moments == ()
    on = build(passive_moments=True)
    m = next(p for p in on.passive_moments if p.coordinate == "elbow_flexion")
    lo, hi = m.q_low, m.q_high
    assert m.moment(lo, 0.0) == pytest.approx(1.0 - math.exp(-10.0 * (hi - lo)))
    assert m.moment((lo + hi) / 2, 0.0) == pytest.approx(0.0, abs=1e-9)
    assert m.moment((lo + hi) / 2, 2.0) == pytest.approx(-0.2, abs=1e-9)
