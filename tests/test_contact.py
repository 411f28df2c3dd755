"""The contact rule of the sampled robot (avoidance/contact.py): its cases, and its two forms."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from besselnav.avoidance.contact import ContactRule
from helpers import examples


def after_a_switch(reading: float, hysteresis: float = 0.0, at: int = 0) -> ContactRule:
    """A rule that switched at sample ``at`` with ``reading``, the reversal taking effect there."""
    rule = ContactRule(hysteresis)
    assert rule.decide(at, reading) == "switch"
    rule.switched(reading, speed_before=1.0)
    assert not rule.applied(at, speed=-0.5, command=-0.5)
    return rule


def test_an_armed_contact_switches_and_a_reading_above_the_hysteresis_rearms() -> None:
    rule = ContactRule(hysteresis=0.01)
    assert [rule.decide(k, r) for k, r in enumerate([0.3, 0.1, 0.0])] == [None, None, "switch"]
    rule.switched(0.0, speed_before=2.0)
    rule.applied(2, speed=-1.0, command=-1.0)
    assert [rule.decide(k, r) for k, r in enumerate([0.004, 0.01], start=3)] == [None, None]
    assert not rule.armed  # 0.01 is not above the hysteresis
    assert rule.decide(5, 0.011) is None and rule.armed
    assert rule.decide(6, -0.001) == "switch"  # a new contact from outside


def test_a_contact_still_approaching_after_the_reversal_switches_again() -> None:
    rule = after_a_switch(-0.01)
    # Rising (the robot leaves), then falling again after a cusp: switch on the first fall.
    assert [rule.decide(k, r) for k, r in enumerate([-0.006, -0.004, -0.005], start=1)] == [
        None,
        None,
        "switch",
    ]


def test_a_fall_right_after_the_reversal_or_below_the_floor_is_zeno() -> None:
    rule = after_a_switch(-0.01)
    assert rule.decide(1, -0.011) == "zeno"  # the reversal did not take the robot out
    rule = after_a_switch(-0.01)
    assert rule.decide(1, -0.002) is None
    assert rule.decide(2, -0.0105) == "zeno"  # deeper than the first contact
    rule = after_a_switch(-0.01, hysteresis=0.001)
    assert rule.decide(1, -0.0105) is None  # within the hysteresis of the peak: noise
    assert rule.decide(2, -0.0111) == "zeno"  # below the floor less the hysteresis


def test_contacts_are_ignored_until_the_wheels_have_reversed() -> None:
    rule = ContactRule(hysteresis=0.0)
    assert rule.decide(0, -0.001) == "switch"
    rule.switched(-0.001, speed_before=1.0)
    # The wheels brake: the applied speed keeps its sign while the command has reversed.
    for k, (reading, speed) in enumerate([(-0.002, 0.6), (-0.003, 0.2)]):
        assert rule.applied(k, speed=speed, command=-1.0)
        assert rule.decide(k + 1, reading) is None
    assert not rule.applied(3, speed=-0.2, command=-1.0)
    assert rule.reversed_at == 3 and rule.floor == -0.003 and rule.peak == -0.003
    assert rule.decide(4, -0.0025) is None  # rising after the reversal
    assert rule.decide(5, -0.0031) == "zeno"  # below the floor


def test_braking_ends_when_the_command_returns_to_the_old_direction() -> None:
    """A cusp of the new segment during braking: the wheels never reverse, but the rule must not
    wait for ever (it would ignore contacts while the robot drives in)."""
    rule = ContactRule(hysteresis=0.0)
    assert rule.decide(0, -0.001) == "switch"
    rule.switched(-0.001, speed_before=1.0)
    assert rule.applied(0, speed=0.5, command=-0.1)
    assert not rule.applied(1, speed=0.6, command=0.2)
    assert rule.decide(2, -0.002) == "zeno"


def test_missing_readings_change_nothing() -> None:
    rule = after_a_switch(-0.01)
    assert rule.decide(1, math.nan) is None
    assert rule.peak == -0.01 and not rule.armed
    assert rule.decide(2, math.inf) is None and rule.armed  # out of range: far


readings_strategy = st.lists(
    st.one_of(
        st.floats(-0.05, 0.05),
        st.sampled_from([math.nan, math.inf, 0.0]),
    ),
    min_size=1,
    max_size=40,
)


@settings(max_examples=examples(300), deadline=None)
@given(
    readings=readings_strategy,
    hysteresis=st.sampled_from([0.0, 0.002, 0.01]),
    start=st.sampled_from(["armed", "switched"]),
    first=st.floats(-0.05, 0.0),
)
def test_the_chunked_form_takes_the_samples_the_step_by_step_form_takes(
    readings, hysteresis, start, first
) -> None:
    """``first_decision``/``advance`` (the engine's chunks) against ``decide`` sample by sample:
    the same first sample that calls for a switch or a stop, and the same state before it."""

    def fresh() -> ContactRule:
        if start == "armed":
            return ContactRule(hysteresis)
        return after_a_switch(first, hysteresis, at=-10)

    one_by_one = fresh()
    expected = len(readings)
    for k, reading in enumerate(readings):
        before = (one_by_one.armed, one_by_one.peak)
        if one_by_one.decide(k, reading) is not None:
            expected = k
            break
    else:
        before = (one_by_one.armed, one_by_one.peak)

    chunked = fresh()
    values = np.array(readings, dtype=float)
    index, rearm_at = chunked.first_decision(values)
    assert index == expected
    chunked.advance(values[:index], rearm_at)
    assert chunked.armed == before[0]
    if not chunked.armed:
        assert chunked.peak == before[1]


def test_a_missing_reading_while_braking_leaves_the_floor_and_the_peak() -> None:
    rule = ContactRule(hysteresis=0.0)
    assert rule.decide(0, -0.002) == "switch"
    rule.switched(-0.002, speed_before=1.0)
    assert rule.applied(0, speed=0.5, command=-1.0)
    assert rule.decide(1, -0.004) is None
    assert rule.decide(2, math.nan) is None
    assert (rule.floor, rule.peak) == (-0.004, -0.004)


def test_readings_outside_but_within_the_hysteresis_raise_the_peak() -> None:
    """After the reversal the robot leaves to 5 mm (within h = 10 mm: not re-armed), then comes
    back: the peak is then 5 mm, so a contact at -6 mm is an approach (below 5 - 10 mm)."""
    rule = after_a_switch(-0.01, hysteresis=0.01)
    assert rule.decide(1, 0.005) is None and not rule.armed
    assert rule.peak == 0.005
    assert rule.decide(2, -0.004) is None  # within the hysteresis of the peak
    assert rule.decide(3, -0.006) == "switch"


def test_zeno_by_the_first_sample_after_the_reversal_alone() -> None:
    """At the floor (not below it), but at the first sample after the reversal: zeno."""
    rule = after_a_switch(-0.01)
    assert rule.decide(1, -0.01) == "zeno"


def test_at_the_floor_is_a_switch_and_below_it_less_the_hysteresis_is_zeno() -> None:
    rule = after_a_switch(-0.01)
    assert rule.decide(1, -0.005) is None
    assert rule.decide(2, -0.01) == "switch"  # back at the floor: not deeper
    rule = after_a_switch(-0.01, hysteresis=0.001)
    assert rule.decide(1, -0.004) is None
    assert rule.decide(2, -0.0095) == "switch"  # an approach, above the floor
    rule = after_a_switch(-0.01, hysteresis=0.001)
    assert rule.decide(1, -0.004) is None
    assert rule.decide(2, -0.0111) == "zeno"


def test_braking_follows_the_sign_of_the_speed_before_the_switch() -> None:
    for before in (1.0, -1.0):
        rule = ContactRule(hysteresis=0.0)
        assert rule.decide(0, -0.001) == "switch"
        rule.switched(-0.001, speed_before=before)
        assert rule.braking == before
        # Still moving the old way, commanded the new way: braking goes on.
        assert rule.applied(0, speed=0.5 * before, command=-before)
        # The command has returned to the old direction: braking ends there.
        assert not rule.applied(1, speed=0.4 * before, command=0.1 * before)
        assert rule.reversed_at == 1


def test_braking_keeps_the_deepest_reading_as_the_floor_and_the_last_as_the_peak() -> None:
    rule = ContactRule(hysteresis=0.0)
    assert rule.decide(0, -0.001) == "switch"
    rule.switched(-0.001, speed_before=1.0)
    assert rule.applied(0, speed=0.5, command=-1.0)
    assert rule.decide(1, -0.003) is None
    assert rule.applied(1, speed=0.2, command=-1.0)
    assert rule.decide(2, -0.002) is None  # turning round while still braking
    assert (rule.floor, rule.peak) == (-0.003, -0.002)


def test_a_second_switch_above_the_floor_keeps_the_floor() -> None:
    rule = after_a_switch(-0.01)
    assert rule.decide(1, -0.005) is None
    assert rule.decide(2, -0.008) == "switch"
    rule.switched(-0.008, speed_before=1.0)
    assert not rule.applied(2, speed=-0.5, command=-0.5)
    assert rule.floor == -0.01
    assert rule.decide(3, -0.004) is None
    assert rule.decide(4, -0.009) == "switch"  # above the first contact's floor: no zeno


def test_braking_ends_at_a_standstill_but_not_at_a_zero_command() -> None:
    rule = ContactRule(hysteresis=0.0)
    assert rule.decide(0, -0.001) == "switch"
    rule.switched(-0.001, speed_before=1.0)
    assert rule.applied(0, speed=0.3, command=0.0)  # the command is not the old direction
    assert not rule.applied(1, speed=0.0, command=-1.0)  # stopped: the reversal is under way
