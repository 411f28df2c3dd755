"""Bad input to a scenario: each error names the parameter and its allowed range."""

from __future__ import annotations

import pytest

from besselnav import (
    BesselController,
    Circle,
    Goal,
    Pose,
    Scenario,
    SimulationSettings,
    paper_scenario,
)
from besselnav.engines import check


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: Pose(float("nan"), 0.0, 1.0), "x: must be a finite number"),
        (lambda: Pose(0.0, 0.0, float("inf")), "theta: must be a finite number"),
        (lambda: Circle(0.0, 0.0, -0.3), r"obstacle.radius: must be > 0"),
        (lambda: Circle(0.0, 0.0, 0.0), r"obstacle.radius: must be > 0"),
        (lambda: Circle(float("nan"), 0.0, 1.0), "obstacle.x: must be a finite number"),
        (lambda: Goal(tolerance=0.0), "goal.tolerance: must be > 0"),
        (lambda: SimulationSettings(engine=""), "engine: must be an engine's name"),
        (lambda: check(paper_scenario("bessel", "euler")), "engine: must be one of 'analytic'"),
        (lambda: SimulationSettings(theta_stop=-1.0), "theta_stop: must be > 0"),
        (lambda: SimulationSettings(max_switches=-1), "max_switches: must be an integer >= 0"),
        (lambda: SimulationSettings(samples=1), "samples: must be an integer >= 2"),
        (
            lambda: Scenario(start=Pose(1.0, 1.0, 0.0)),
            r"start.theta: must differ from goal.theta.*cannot turn.*turn in place first",
        ),
        (
            lambda: Scenario(start=Pose(1.0, 1.0, 0.5), goal=Goal(theta=0.5)),
            "start.theta: must differ from goal.theta",
        ),
        (
            lambda: Scenario(start=Pose(1.0, 1.0, 5e-5)),
            r"start.theta: \|start.theta - goal.theta\| must be > theta_stop",
        ),
        (
            lambda: Scenario(start=Pose(0.1, 0.0, 1.0), regions=(Circle(0.0, 0.0, 0.5),)),
            r"start: must lie outside every avoidance region.*obstacles\[0\]",
        ),
        (
            lambda: Scenario(
                start=Pose(3.0, 0.0, 1.0),
                controller=BesselController(terms=2),
                regions=(Circle(0.0, 0.0, 0.5),),
            ),
            "terms: must be >= 3 when there are avoidance regions",
        ),
        (
            # The fields are valid; what the engine needs of them is asked when it runs.
            lambda: check(
                Scenario(
                    start=Pose(3.0, 0.0, 1.0),
                    controller=BesselController(basis="small-angle"),
                    settings=SimulationSettings(engine="analytic"),
                )
            ),
            "engine: 'analytic' needs a basis",
        ),
    ],
)
def test_bad_input_is_a_value_error_naming_the_parameter(build, message) -> None:
    with pytest.raises(ValueError, match=message):
        build()


def test_scenario_round_trips_to_a_plain_dict() -> None:
    scenario = Scenario(start=Pose(1.5, -5.0, 2.0), regions=(Circle(0.3, -1.2, 0.3),))
    data = scenario.to_dict()
    assert data["robot"] == {"x": 1.5, "y": -5.0, "theta": 2.0}
    assert data["obstacles"] == [{"shape": "circle", "x": 0.3, "y": -1.2, "radius": 0.3}]
    assert data["controller"]["basis"] == "bessel"
