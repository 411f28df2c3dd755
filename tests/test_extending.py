"""docs/extending.md's examples, run as written: a user-defined region (a capsule) and a
user-defined basis (the Bessel basis with weighted columns), with the analytic, ode and sampled
engines; a controller (a pure-pursuit follower), a sensor (a compass) and a plant (motors with a
lag), each registered by one line and run through the loop in the benchmark's runs."""

from __future__ import annotations

import math
import os
import re
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import besselnav as bn
from besselnav.bench.controllers import CONTROLLERS, make_controller
from besselnav.bench.loop import run_case
from besselnav.bench.world import Case, Limits, World
from besselnav.core.obstacles import SHAPES, Region
from besselnav.engines.batch import simulate_batch
from besselnav.loop import PLANTS, SENSORS
from helpers import nearest_sample_distance

DOC = Path(__file__).resolve().parents[1] / "docs" / "extending.md"
START = bn.Pose(1.5, -5.0, 2.0)  # the paper's start


@pytest.fixture(scope="module")
def doc(tmp_path_factory: pytest.TempPathFactory) -> Iterator[SimpleNamespace]:
    """The namespace the document's Python blocks define, executed in order (in a directory of
    their own: one writes a benchmark's output)."""
    namespace: dict[str, object] = {}
    here = Path.cwd()
    os.chdir(tmp_path_factory.mktemp("extending"))
    try:
        for block in re.findall(r"```python\n(.*?)```", DOC.read_text(), re.DOTALL):
            # dont_inherit: not this module's `from __future__ import annotations`, which would
            # turn the ClassVar annotations into strings dataclasses cannot resolve outside a
            # module.
            exec(compile(block, str(DOC), "exec", dont_inherit=True), namespace)
    finally:
        os.chdir(here)
    yield SimpleNamespace(**namespace)
    # Registered by the document's decorator and lines.
    SHAPES.pop("capsule", None)
    CONTROLLERS.pop("pure-pursuit", None)
    SENSORS.pop("compass", None)
    PLANTS.pop("lagged", None)


@pytest.fixture(scope="module")
def capsule(doc: SimpleNamespace) -> Region:
    # The document's own capsule: across the paper's path, a little before its circle.
    return doc.Capsule((-0.2, -1.6), (0.8, -1.0), 0.15)


def test_the_capsule_is_a_region_with_its_true_signed_distance(capsule: Region) -> None:
    """Against the distance to 20,001 points along the segment (error below 3e-5 m)."""
    rng = np.random.default_rng(3)
    points = rng.uniform([-1.0, -2.5], [1.5, 0.0], size=(2000, 2))
    along = np.linspace(0.0, 1.0, 20_001)[:, None]
    segment = np.array([-0.2, -1.6]) + along * np.array([1.0, 0.6])
    nearest = nearest_sample_distance(points, segment)
    np.testing.assert_allclose(capsule.clearance(points), nearest - 0.15, atol=3e-5)
    assert isinstance(capsule, Region)
    assert capsule.describe() == "capsule start (-0.2, -1.6), end (0.8, -1), radius 0.15"
    assert capsule.grown(0.05).clearance(points).tolist() == pytest.approx(
        (capsule.clearance(points) - 0.05).tolist(), abs=1e-15
    )


def test_a_scenario_file_names_the_capsule(doc: SimpleNamespace, capsule, tmp_path) -> None:
    toml = re.search(r"```toml\n(.*?)```", DOC.read_text(), re.DOTALL)
    assert toml is not None
    path = tmp_path / "capsule.toml"
    path.write_text("version = 1\n[robot]\nx = 1.5\ny = -5.0\ntheta = 2.0\n" + toml.group(1))
    scenario = bn.load_scenario(path)
    assert scenario.regions == (capsule,)
    assert scenario.regions[0].to_dict() == {
        "shape": "capsule",
        "start": [-0.2, -1.6],
        "end": [0.8, -1.0],
        "radius": 0.15,
    }
    path.write_text(path.read_text().replace("radius = 0.15\n", ""))
    with pytest.raises(bn.ScenarioError, match=r"obstacles\[0\].radius: missing"):
        bn.load_scenario(path)
    path.write_text(path.read_text().replace('"capsule"', '"capsul"'))
    with pytest.raises(bn.ScenarioError, match="did you mean 'capsule'"):
        bn.load_scenario(path)


def _run(engine: str, regions: tuple[Region, ...], controller: bn.BesselController):
    settings = bn.SimulationSettings(engine=engine)
    return bn.simulate(
        bn.Scenario(start=START, controller=controller, regions=regions, settings=settings)
    )


def test_every_case_by_case_engine_avoids_the_capsule(capsule: Region) -> None:
    # a = -0.001: the paper's path (a only sets its time scale) in 10 times fewer samples.
    controller = bn.BesselController(a=-0.001)
    analytic, ode, sampled = (
        _run(e, (capsule,), controller) for e in ("analytic", "ode", "sampled")
    )
    for result in (analytic, ode):
        assert result.status == "converged" and result.switches == 1
        assert result.min_clearance >= -1e-9
    hit = np.array([analytic.events[0].x, analytic.events[0].y])
    assert abs(float(capsule.clearance(hit))) < 1e-9  # the switch is on the boundary
    np.testing.assert_allclose([ode.events[0].x, ode.events[0].y], hit, atol=1e-8)
    # The sampled robot reads its distance once a period: it switches at most one period's
    # travel past the boundary, and goes no deeper than that.
    assert sampled.status == "converged" and sampled.switches == 1
    step = float(np.max(np.abs(sampled.u1))) / sampled.scenario.settings.rate
    switch = np.array([sampled.events[0].x, sampled.events[0].y])
    assert np.linalg.norm(switch - hit) <= step
    assert sampled.penetration <= step


def test_the_batch_engine_refuses_the_capsule_by_name(capsule: Region) -> None:
    scenario = bn.Scenario(start=START, regions=(capsule,))
    with pytest.raises(ValueError, match="'capsule'"):
        simulate_batch(scenario, np.array([1.5]), np.array([-5.0]), np.array([2.0]))


def test_unit_weights_are_the_bessel_basis(doc: SimpleNamespace, capsule: Region) -> None:
    weighted = _run(
        "analytic", (capsule,), bn.BesselController(basis=doc.WeightedBessel((1.0,) * 3))
    )
    plain = _run("analytic", (capsule,), bn.BesselController())
    np.testing.assert_allclose(weighted.coefficients, plain.coefficients, rtol=1e-12)
    np.testing.assert_allclose(weighted.x, plain.x, rtol=0, atol=1e-12)


def test_weights_change_the_fit_but_not_the_dynamics(doc: SimpleNamespace, capsule) -> None:
    basis = doc.WeightedBessel((1.0, 4.0, 16.0))
    controller = bn.BesselController(basis=basis)
    # The fit is the minimum-norm solution of G W C' = X0: exact, and orthogonal to the null
    # space of G W (from an SVD, not from the package's solver).
    c = controller.fit(START.x, START.y, START.theta)
    gw = basis.position_matrix(START.theta, 3)
    np.testing.assert_allclose(gw @ c, [START.x, START.y], atol=1e-12)
    null = np.linalg.svd(gw)[2][-1]
    assert abs(float(null @ c)) < 1e-12 * float(np.linalg.norm(c))
    plain_c = bn.BesselController().fit(START.x, START.y, START.theta)
    assert not np.allclose(c * basis.weights, plain_c, rtol=1e-3)  # another member of the family
    # The path is still the motion of eq. (2): the ode engine, which integrates it, agrees.
    runs = {
        e: _run(e, (capsule,), bn.BesselController(a=-0.001, basis=basis))
        for e in ("analytic", "ode", "sampled")
    }
    assert all(r.status == "converged" for r in runs.values())
    analytic, ode = runs["analytic"], runs["ode"]
    np.testing.assert_allclose(
        [ode.final_x, ode.final_y], [analytic.final_x, analytic.final_y], atol=1e-8
    )
    np.testing.assert_allclose(
        [ode.events[0].x, ode.events[0].y], [analytic.events[0].x, analytic.events[0].y], atol=1e-8
    )
    assert analytic.path_length == pytest.approx(ode.path_length, rel=1e-7)


# -- a controller, a sensor, a plant ---------------------------------------------------------------

EMPTY = World((), (-1.0, 10.0, -2.0, 2.0))


def test_the_pure_pursuit_follower_is_a_controller_of_the_benchmark(doc: SimpleNamespace) -> None:
    assert CONTROLLERS["pure-pursuit"] is doc.PurePursuit
    # The document's run of a suite: every case ran it, each to one of the benchmark's endings.
    runs = [run for run in doc.results["runs"] if run["controller"] == "pure-pursuit"]
    assert len(runs) == 3
    assert doc.results["summary"]["pure-pursuit"]["random-circles"]["runs"] == 3
    # On the line, heading along it: it never turns.  From rest at 4 m/s^2 and 20 Hz the speed
    # is 0.2, 0.4, 0.6, 0.8, then 1 m/s: after n >= 4 periods x = 0.1 + 0.05 (n - 4), and the
    # goal at x = 8.02 (tolerance 0.25 m) is reached at x >= 7.77: n = 158, x = 7.8.
    on_line = Case("t", 0, EMPTY, (0.0, 0.0, 0.0), (8.02, 0.0))
    record = run_case(make_controller("pure-pursuit"), on_line, Limits())
    assert record.status == "success" and record.steps == 158
    assert np.all(record.y == 0.0) and np.all(record.omega == 0.0)
    assert record.x[-1] == pytest.approx(7.8)
    # Heading 0.6 rad off the line, it leaves it and comes back: within 2 cm over the last metres.
    turned = Case("t", 1, EMPTY, (0.0, 0.0, 0.6), (8.02, 0.0))
    record = run_case(make_controller("pure-pursuit"), turned, Limits())
    assert record.status == "success"
    assert np.max(np.abs(record.y)) > 0.05  # it did leave the line
    assert np.max(np.abs(record.y[record.x > 5.0])) < 0.02


class _Reads:
    """A controller that keeps what it is given and drives straight ahead."""

    name, map_given, ending = "reads", False, None

    def __init__(self, sensors):
        self.sensors, self.given = sensors, []

    def reset(self, task):
        self.ending = None

    def compute_command(self, readings):
        self.given.append(readings)
        return 1.0, 0.4

    def counters(self):
        return {}


def test_the_compass_gives_the_heading_to_its_resolution(doc: SimpleNamespace) -> None:
    assert SENSORS["compass"] is doc.Compass
    controller = _Reads(("compass", "pose"))
    run_case(controller, Case("t", 0, EMPTY, (0.0, 0.0, 0.3), (8.0, 0.0)), Limits(time_limit=2.0))
    resolution = doc.Compass().resolution
    for readings in controller.given:
        true = readings.pose[2]
        assert readings.heading == resolution * round(true / resolution)
        assert abs(readings.heading - true) <= 0.5 * resolution + 1e-15
    assert len({r.heading for r in controller.given}) > 3  # it turned through several steps


def test_the_lagged_plant_follows_the_command_with_its_lag(doc: SimpleNamespace) -> None:
    assert PLANTS["lagged"] is doc.LaggedPlant
    free = Limits(max_acceleration=1e9, max_turn_acceleration=1e9, time_limit=1.0)
    controller = _Reads(())
    case = Case("t", 0, EMPTY, (0.0, 0.0, 0.0), (8.0, 0.0))
    record = run_case(controller, case, free, plant="lagged")
    # From rest, v_k = (1 - q^(k+1)) u with q = exp(-T / tau): by hand, for u = (1, 0.4).
    q = math.exp(-0.05 / 0.2)
    k = np.arange(record.steps)
    np.testing.assert_allclose(record.v, 1.0 - q ** (k + 1), rtol=1e-12)
    np.testing.assert_allclose(record.omega, 0.4 * (1.0 - q ** (k + 1)), rtol=1e-12)
    kinematic = run_case(_Reads(()), case, free)
    assert np.all(kinematic.v == 1.0)
    assert record.path_length < kinematic.path_length
    with pytest.raises(ValueError, match="no plant 'nothing'"):
        run_case(_Reads(()), case, free, plant="nothing")
