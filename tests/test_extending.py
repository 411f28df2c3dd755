"""docs/extending.md's examples, run as written: a user-defined region (a capsule) and a
user-defined basis (the Bessel basis with weighted columns), with the analytic, ode and sampled
engines."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import besselnav as bn
from besselnav.core.obstacles import SHAPES, Region
from besselnav.engines.batch import simulate_batch
from helpers import nearest_sample_distance

DOC = Path(__file__).resolve().parents[1] / "docs" / "extending.md"
START = bn.Pose(1.5, -5.0, 2.0)  # the paper's start


@pytest.fixture(scope="module")
def doc() -> Iterator[SimpleNamespace]:
    """The namespace the document's Python blocks define, executed in order."""
    namespace: dict[str, object] = {}
    for block in re.findall(r"```python\n(.*?)```", DOC.read_text(), re.DOTALL):
        # dont_inherit: not this module's `from __future__ import annotations`, which would turn
        # the ClassVar annotations into strings that dataclasses cannot resolve outside a module.
        exec(compile(block, str(DOC), "exec", dont_inherit=True), namespace)
    yield SimpleNamespace(**namespace)
    SHAPES.pop("capsule", None)  # registered by the document's decorator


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
