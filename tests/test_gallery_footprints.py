"""The benchmark gallery's footprints: the robot's body drawn every second along each path
(issue #27's figures), its outline against a hand computation."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("matplotlib")


def test_a_rectangle_is_turned_by_the_heading_about_the_pose():
    from besselnav.plots.bench import footprint_outline

    x, y, theta = 1.0, 2.0, math.pi / 6
    outline = footprint_outline(x, y, theta, 0.31, rectangle=(0.5, 0.3))
    c, s = math.cos(theta), math.sin(theta)  # sqrt(3)/2, 1/2

    def corner(along: float, across: float) -> tuple[float, float]:
        return (x + along * c - across * s, y + along * s + across * c)

    expected = [corner(0.25, 0.15), corner(-0.25, 0.15), corner(-0.25, -0.15), corner(0.25, -0.15)]
    np.testing.assert_allclose(outline, expected, atol=1e-15)
    # The front-left corner by hand: (1 + 0.25 sqrt(3)/2 - 0.075, 2 + 0.125 + 0.15 sqrt(3)/2).
    assert outline[0] == pytest.approx((1.0 + 0.125 * math.sqrt(3) - 0.075, 2.125 + 0.075 * 3**0.5))


def test_a_disc_is_the_robots_radius_about_the_pose():
    from besselnav.plots.bench import DISC_POINTS, footprint_outline

    for rectangle, theta in ((None, 0.7), ((0.5, 0.3), None)):  # no rectangle, or no heading
        outline = footprint_outline(3.0, -1.0, theta, 0.31, rectangle)
        assert outline.shape == (DISC_POINTS, 2)
        np.testing.assert_allclose(np.hypot(outline[:, 0] - 3.0, outline[:, 1] + 1.0), 0.31)


def test_footprints_come_every_second_of_the_run():
    from besselnav.plots.bench import footprint_poses

    x = np.arange(100) * 0.1
    run = {"path": [x.tolist(), (2 * x).tolist(), (0.01 * x).tolist()], "steps": 99}
    # 100 samples at 20 Hz: 4.95 s, footprints at 0, 1, 2, 3, 4 s (samples 0, 20, ..., 80).
    poses = footprint_poses(run, 20.0)
    assert [p[0] for p in poses] == pytest.approx([0.0, 2.0, 4.0, 6.0, 8.0])
    assert [p[2] for p in poses] == pytest.approx([0.0, 0.02, 0.04, 0.06, 0.08])
    # A long run is kept every (steps + 1) // 400-th sample: 1,000 samples, every 2nd (500
    # points, sample 2 i at point i), footprints at the points of samples 0, 20, ...
    x = np.arange(500) * 0.1
    long = {"path": [x.tolist(), x.tolist()], "steps": 999}
    poses = footprint_poses(long, 20.0)
    assert len(poses) == 50  # 49.95 s
    assert poses[1] == pytest.approx((1.0, 1.0, None))  # sample 20: point 10, no heading
    assert footprint_poses({"path": [[0.0], [0.0]]}, 20.0) == []  # no sample count: none


def test_the_gallery_draws_each_footprint_where_the_path_is():
    from matplotlib.collections import PolyCollection

    from besselnav.plots.bench import footprint_outline, footprint_poses, gallery_figure
    from test_plots import synthetic_bench

    results = synthetic_bench()
    results["settings"]["limits"] = {"rate": 20.0, "robot_radius": 0.33}
    results["settings"]["footprint"] = {"shape": "rectangle", "length": 0.5, "width": 0.3}
    for run in results["_gallery"]["paths"]:
        x = np.asarray(run["path"][0])
        run["path"].append(np.arctan2(np.gradient(np.sin(x)), np.gradient(x)).tolist())
        run["steps"] = len(x) - 1  # 50 samples: 2.45 s, footprints at 0, 1 and 2 s
    fig = gallery_figure(results)
    ax = fig.axes[0]
    drawn = [c for c in ax.collections if isinstance(c, PolyCollection)]
    runs = [r for r in results["_gallery"]["paths"] if r["case"] == 0]
    assert len(drawn) == len(runs) == 2
    for collection, run in zip(drawn, runs, strict=True):
        poses = footprint_poses(run, 20.0)
        assert len(poses) == 3
        for path, (x, y, theta) in zip(collection.get_paths(), poses, strict=True):
            expected = footprint_outline(x, y, theta, 0.33, (0.5, 0.3))
            np.testing.assert_allclose(path.vertices[:4], expected, atol=1e-12)
