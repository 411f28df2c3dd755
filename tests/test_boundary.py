"""What happens at a boundary hit (engines/boundary.py): the paper's switch, or the status that
ends the run, decided once for the hybrid loop, the sampled engine and the benchmark."""

from __future__ import annotations

import numpy as np
import pytest

import besselnav as bn
from besselnav.avoidance.boundary import BoundaryRule, closed_form_rounding
from besselnav.core import rules

CONTROLLER = bn.BesselController()  # the paper's gains
THETA = 0.7
COEFFICIENTS = CONTROLLER.fit(1.5, -5.0, 2.0)


def test_a_hit_with_switches_left_is_eq_6() -> None:
    outcome = BoundaryRule(CONTROLLER, 3, 1e-9).at_hit(THETA, COEFFICIENTS, 2)
    assert outcome.status is None and outcome.solution is not None
    expected = CONTROLLER.switch_solution(THETA, COEFFICIENTS)
    np.testing.assert_array_equal(outcome.solution.coefficients, expected.coefficients)
    # Eq. (6): the position is kept and the forward speed multiplied by beta.
    before = CONTROLLER.position(THETA, COEFFICIENTS)
    np.testing.assert_allclose(
        CONTROLLER.position(THETA, expected.coefficients), before, atol=1e-12
    )
    assert CONTROLLER.forward_speed(THETA, expected.coefficients) == pytest.approx(
        CONTROLLER.beta * CONTROLLER.forward_speed(THETA, COEFFICIENTS), rel=1e-12
    )


def test_the_hit_after_the_last_switch_allowed_ends_the_run() -> None:
    rule = BoundaryRule(CONTROLLER, 3, 1e-9)
    assert rule.at_hit(THETA, COEFFICIENTS, 3).status == "max_switches"
    assert BoundaryRule(CONTROLLER, 0, 1e-9).at_hit(THETA, COEFFICIENTS, 0).status == "max_switches"


@pytest.mark.parametrize("share", [0.24, 0.26])
def test_an_unresolved_hit_ends_the_run_precision_lost(share: float) -> None:
    depth = 1e-9
    outcome = BoundaryRule(CONTROLLER, 5, depth).at_hit(THETA, COEFFICIENTS, 0, share * depth)
    assert outcome.status == (None if share < 0.25 else "precision_lost")


def test_a_switch_the_closed_form_cannot_resolve_ends_the_run_precision_lost() -> None:
    # Coefficients whose terms cancel: the same position from terms a million times larger.
    null = np.linalg.svd(CONTROLLER.basis.position_matrix(THETA, 3))[2][-1]
    for scale, expected in ((1.0, None), (1e9, "precision_lost")):
        coefficients = COEFFICIENTS + scale * null
        rule = BoundaryRule(CONTROLLER, 5, 1e-9)
        after = CONTROLLER.switch_solution(THETA, coefficients).coefficients
        rounding = closed_form_rounding(CONTROLLER, THETA, after)
        assert (rounding > 0.25e-9) == (expected is not None)
        assert rule.at_hit(THETA, coefficients, 0).status == expected


def test_the_root_uncertainty_is_the_rules_hit_rounding() -> None:
    rule = BoundaryRule(CONTROLLER, 5, 1e-9)
    speed = CONTROLLER.forward_speed(THETA, COEFFICIENTS) / CONTROLLER.a  # w = (H/a) C
    expected = rules.hit_rounding(speed, CONTROLLER.beta, float(np.log(THETA)))
    assert rule.root_uncertainty(THETA, COEFFICIENTS) == pytest.approx(expected, rel=1e-12)
