"""The figures: what can be checked without looking at them.

Drawing cost that does not grow with the data (one collection for all circles, an image for a
sweep), the entries a reader needs in the legends, time axes that show the start of a run, the
marks of runs that stopped short, and files that are written.  Timing targets are measured by
``benchmarks/bench_figures.py``, not here.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.collections import EllipseCollection, PathCollection
from matplotlib.figure import Figure
from matplotlib.image import AxesImage
from matplotlib.quiver import Quiver
from matplotlib.ticker import MaxNLocator

from besselnav import Circle, simulate
from besselnav.io.scenario_file import load_scenario
from besselnav.result import SimulationResult
from besselnav.studies.comparison import CONTROLLERS, ComparisonResult
from besselnav.studies.paper import paper_scenario
from besselnav.studies.rate_study import RatePoint, RateStudy

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.fixture(scope="module")
def paper_run() -> SimulationResult:
    return simulate(paper_scenario("bessel", "analytic"))


@pytest.fixture(scope="module")
def stopped_run() -> SimulationResult:
    return simulate(paper_scenario("small-angle", "ode"))


def with_regions(result: SimulationResult, regions: tuple[Circle, ...]) -> SimulationResult:
    """The same run drawn with other regions: the figures' cost is what is tested, not the run."""
    return dataclasses.replace(
        result, scenario=dataclasses.replace(result.scenario, regions=regions)
    )


def circles(count: int, seed: int = 0) -> tuple[Circle, ...]:
    rng = np.random.default_rng(seed)
    return tuple(
        Circle(float(x), float(y), float(r))
        for x, y, r in zip(
            rng.uniform(-10, 10, count),
            rng.uniform(-12, 8, count),
            rng.uniform(0.02, 0.06, count),
            strict=True,
        )
    )


def legend_texts(ax: Axes) -> list[str]:
    legend = ax.get_legend()
    assert legend is not None
    return [text.get_text() for text in legend.get_texts()]


def test_importing_the_style_module_leaves_matplotlib_out() -> None:
    code = "import sys, besselnav.plots.style; sys.exit(3 if 'matplotlib' in sys.modules else 0)"
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


def test_circles_are_one_collection_whatever_their_number(paper_run) -> None:
    from besselnav.plots.trajectory import trajectory_figure

    artists = []
    for count in (1, 10, 2000):
        ax = trajectory_figure(with_regions(paper_run, circles(count))).axes[0]
        (collection,) = [c for c in ax.collections if isinstance(c, EllipseCollection)]
        assert len(collection.get_offsets()) == count
        np.testing.assert_allclose(collection.get_offsets()[0], circles(count)[0].centre)
        artists.append(len(ax.get_children()))
    assert artists[0] == artists[1] == artists[2]


def test_start_and_goal_arrows_follow_the_path_not_the_window(paper_run) -> None:
    from besselnav.plots.plane import path_scale
    from besselnav.plots.trajectory import trajectory_figure

    # Circles 100 m out widen the window twentyfold; the pose arrows keep the path's size.
    far = (*paper_run.scenario.regions, Circle(100.0, 100.0, 1.0))
    run = with_regions(paper_run, far)
    ax = trajectory_figure(run).axes[0]
    lengths = [
        float(np.hypot(*(np.subtract(a.xy, a.xyann))))
        for a in ax.texts
        if getattr(a, "arrow_patch", None) is not None
    ]
    assert len(lengths) == 2
    np.testing.assert_allclose(lengths, 0.07 * path_scale(run), rtol=1e-9)
    assert path_scale(run) < 10.0


def test_path_legend_names_the_region_the_switches_and_a_short_end(paper_run, stopped_run):
    from besselnav.plots.trajectory import plot_path

    for run in (paper_run, stopped_run):
        ax = Figure().add_subplot()
        plot_path(run, ax)
        texts = legend_texts(ax)
        assert "avoidance region" in texts
        assert f"switch ({run.switches})" in texts
        ends = [t for t in texts if t.startswith("end:")]
        assert len(ends) == (0 if run.status == "converged" else 1)
    assert stopped_run.status == "stopped"
    assert ends[0].startswith("end: stopped, 0.98 m short")


def test_direction_arrows_point_the_way_the_path_is_travelled(paper_run) -> None:
    from besselnav.plots.trajectory import plot_path

    run = paper_run
    ax = Figure().add_subplot()
    plot_path(run, ax)
    (quiver,) = [c for c in ax.collections if isinstance(c, Quiver)]
    assert quiver.N >= 5
    # Each arrow sits between two samples; the way the robot moves there is u1 (cos, sin)(theta),
    # from the controller's own outputs, not from the samples' differences.
    mid_x, mid_y = 0.5 * (run.x[:-1] + run.x[1:]), 0.5 * (run.y[:-1] + run.y[1:])
    for (x, y), u, v in zip(quiver.XY, quiver.U, quiver.V, strict=True):
        k = int(np.argmin(np.hypot(mid_x - x, mid_y - y)))
        assert np.hypot(mid_x[k] - x, mid_y[k] - y) < 1e-9
        velocity = run.u1[k] * np.array([np.cos(run.theta[k]), np.sin(run.theta[k])])
        assert np.dot(velocity, [u, v]) > 0.9 * np.linalg.norm(velocity)


def test_time_axes_are_logarithmic_from_the_first_sample_after_the_start(paper_run) -> None:
    from besselnav.plots.trajectory import run_figure, timeseries_figure

    first = float(paper_run.t[paper_run.t > 0].min())
    figures = [timeseries_figure(paper_run), run_figure(paper_run, "Fig. 5")]
    panels = [*figures[0].axes, *figures[1].axes[1:]]
    # The paper's figure leaves out u2, which is a theta there: named in the heading's label.
    assert len(panels) == 4 + 3
    assert "u2 = -0.0001 θ" in figures[1].axes[2].get_ylabel()
    for ax in panels:
        assert ax.get_xscale() == "log"
        assert ax.get_xlim()[0] == pytest.approx(first)
    assert "switch (1)" in legend_texts(figures[0].axes[0])


def test_a_run_whose_action_comes_late_keeps_a_linear_time_axis() -> None:
    from besselnav.plots.trajectory import early_action, timeseries_figure

    # The Zeno-like trap bounces faster and faster until its end: on a log axis the bounces
    # would crowd into the last sliver.
    trap = simulate(load_scenario(EXAMPLES / "zeno-trap.toml"))
    assert not early_action(trap)
    fig = timeseries_figure(trap)
    assert all(ax.get_xscale() == "linear" for ax in fig.axes)
    assert fig.axes[-1].get_xlabel() == "t [s]"


def test_no_wide_gap_between_the_path_and_the_time_panels(paper_run) -> None:
    from besselnav.plots.trajectory import run_figure

    fig = run_figure(paper_run, "Fig. 5")
    width = fig.get_size_inches()[0]
    path, panels = fig.axes[0].get_position(), fig.axes[1].get_position()
    # The path's equal scales must not shrink its box away from the panels either.
    fig.canvas.draw()
    drawn = fig.axes[0].get_position()
    assert (panels.x0 - path.x1) * width < 1.2
    assert drawn.x1 == pytest.approx(path.x1)


def test_a_far_excursion_gets_an_inset_of_the_regions_and_the_paper_does_not(paper_run):
    from besselnav.plots.trajectory import plot_path

    excursion = simulate(load_scenario(EXAMPLES / "goal-inside-region.toml"))
    shown = {}
    for name, run in (("excursion", excursion), ("paper", paper_run)):
        ax = Figure(figsize=(8, 6)).add_axes((0.1, 0.1, 0.8, 0.8))
        plot_path(run, ax)
        shown[name] = ax.child_axes
    (inset,) = shown["excursion"]
    assert shown["paper"] == []
    region = excursion.scenario.regions[0]
    x_min, x_max = inset.get_xlim()
    assert x_min < region.x - region.radius and region.x + region.radius < x_max
    assert (x_max - x_min) < 10 * 2 * region.radius


def test_sweep_figure_is_an_image_not_a_marker_per_start() -> None:
    from besselnav.plots.sweep import MAX_BINS, sweep_figure

    for count in (500, 50_000):
        fig = sweep_figure(synthetic_sweep(count))
        maps = fig.axes[0], fig.axes[2]
        for ax in maps:
            assert not any(isinstance(c, PathCollection) for c in ax.collections)
            images = [a for a in ax.get_children() if isinstance(a, AxesImage)]
            assert images and all(max(i.get_array().shape[:2]) <= MAX_BINS for i in images)


def test_sweep_draws_refused_starts_over_the_region_and_the_goal_on_top() -> None:
    from besselnav.plots.sweep import sweep_figure

    ax = sweep_figure(synthetic_sweep(20_000)).axes[0]
    region = max(c.get_zorder() for c in ax.collections if isinstance(c, EllipseCollection))
    images = sorted(a.get_zorder() for a in ax.get_children() if isinstance(a, AxesImage))
    assert len(images) == 2 and images[0] < region < images[1]  # map, region, refused starts
    goal = [line for line in ax.get_lines() if line.get_label() == "goal"]
    assert goal and goal[0].get_zorder() > images[1]
    assert {"avoidance region", "start refused", "goal"} <= set(legend_texts(ax))


def test_binned_maps_take_the_most_common_count_and_the_geometric_mean() -> None:
    from besselnav.core.rules import REJECTED
    from besselnav.plots.sweep import binned_maps

    sweep = synthetic_sweep(30_000)
    maps = binned_maps(sweep)
    ny, nx = maps["switches"].shape
    x0, x1, y0, y1 = sweep.settings["window"]
    result = sweep.result
    ix = np.minimum(((result.x - x0) / (x1 - x0) * nx).astype(int), nx - 1)
    iy = np.minimum(((result.y - y0) / (y1 - y0) * ny).astype(int), ny - 1)
    for row, col in [(0, 0), (ny // 2, nx // 3), (ny - 1, nx - 1)]:
        here = (ix == col) & (iy == row)
        valid = here & (result.status != REJECTED)
        counts = np.bincount(result.switches[valid])
        assert maps["switches"][row, col] == np.argmax(counts)
        expected = np.exp(np.mean(np.log(result.final_distance[valid])))
        assert maps["final_distance"][row, col] == pytest.approx(expected, rel=1e-9)
        assert maps["refused"][row, col] == pytest.approx(1 - valid.sum() / here.sum())


def synthetic_sweep(count: int):
    """A sweep's result made up (no kernel): switches grow towards a region at (0.3, -1.2),
    starts inside it refused."""
    from besselnav.core.rules import CONVERGED, REJECTED
    from besselnav.engines.batch import BatchResult
    from besselnav.studies.sweep import Sweep

    scenario = paper_scenario("bessel", "analytic")
    rng = np.random.default_rng(3)
    window = (-2.5, 4.0, -5.75, 0.75)
    x = rng.uniform(window[0], window[1], count)
    y = rng.uniform(window[2], window[3], count)
    near = np.hypot(x - 0.3, y + 1.2)
    status = np.where(near < 0.3, REJECTED, CONVERGED)
    switches = np.where(status == REJECTED, 0, (3 * np.exp(-near) + rng.uniform(0, 1, count)))
    nan = np.where(status == REJECTED, np.nan, 1.0)
    result = BatchResult(
        x=x,
        y=y,
        theta=np.full(count, 2.0),
        status=status,
        switches=switches.astype(np.int64),
        final_distance=nan * 10.0 ** rng.uniform(-14, -2, count),
        min_clearance=nan * near,
        path_length=nan * 10.0,
        first_switch=np.full((count, 2), np.nan),
        fallback=np.zeros(count, dtype=bool),
    )
    settings = {"window": list(window), "grid": None, "random": count, "seed": 3, "theta": None}
    return Sweep(scenario, settings, result, 1.0)


def synthetic_comparison() -> ComparisonResult:
    """Two headings, one distance; one run below the floor, one ``precision_lost``."""
    headings, distances = np.array([0.5, 2.0]), np.array([3.0])
    final = {run.key: np.full((2, 1, 2), 1e-3) for run in CONTROLLERS}
    final["bessel"][0, 0, 1] = 1e-19
    switches = {run.key: np.array([[[0, 0]], [[7, 1]]]) for run in CONTROLLERS}
    status = {run.key: np.full((2, 1, 2), "converged", dtype="<U16") for run in CONTROLLERS}
    status["polynomial"][1, 0, 0] = "precision_lost"
    return ComparisonResult(
        headings=headings,
        distances=distances,
        bearing=-1.0,
        cases=("free", "region"),
        controllers=CONTROLLERS,
        region_centres=np.zeros((1, 2, 2)),
        region_radius=0.3,
        final_distance=final,
        switches=switches,
        status=status,
        failures=(),
        settings={"a": -1e-4, "beta": -5.0, "terms": 3, "goal_tolerance": 1e-3},
    )


def test_comparison_marks_the_floor_and_precision_lost_and_counts_switches_in_integers():
    from besselnav.plots.comparison import comparison_figure
    from besselnav.studies.comparison import DISTANCE_FLOOR

    fig = comparison_figure(synthetic_comparison())
    free, region, switches = fig.axes[:3]
    below = [line for line in free.get_lines() if line.get_marker() == "v"]
    assert len(below) == 1 and list(below[0].get_ydata()) == [DISTANCE_FLOOR]
    rings = [
        line
        for line in region.get_lines()
        if line.get_markerfacecolor() == "none" and line.get_linestyle() == "None"
    ]
    assert len(rings) == 1 and list(rings[0].get_xdata()) == [0.5]
    locator = switches.yaxis.get_major_locator()
    assert isinstance(locator, MaxNLocator)
    ticks = locator.tick_values(0, 7)
    assert np.all(ticks == np.round(ticks))
    labels = [text.get_text() for text in fig.legends[0].get_texts()]
    assert any(label.startswith("precision_lost") for label in labels)
    assert any(label.startswith("below 1e-16") for label in labels)


def test_comparison_table_has_a_caption_and_marks_precision_lost() -> None:
    from besselnav.studies.comparison import comparison_table

    table = comparison_table(synthetic_comparison())
    caption = table.strip().splitlines()[-1]
    assert caption.startswith("Table: final distance to the goal in metres")
    assert "1 run ended precision_lost (marked *)" in caption
    assert table.count(")*") == 1


def test_rate_study_rings_the_runs_that_stopped(paper_run) -> None:
    from besselnav.plots.hardware import rate_study_figure

    def point(rate: float, status: str) -> RatePoint:
        return RatePoint(
            rate, status, 100, 1, 1e-3 / rate, 2e-3 / rate, 0.1 / rate, 0.1 / rate, None
        )

    study = RateStudy(
        paper_run.scenario, paper_run, (point(1.0, "stopped"), point(10.0, "converged"))
    )
    fig = rate_study_figure(study)
    for ax in fig.axes:
        texts = legend_texts(ax)
        assert any(t.startswith("run ended stopped at 1 Hz") for t in texts)
    # The two curves of the right panel coincide here: the one below is wider.
    to_goal, from_ideal = fig.axes[1].get_lines()[:2]
    assert to_goal.get_linewidth() > 2 * from_ideal.get_linewidth()


def test_every_figure_is_written_and_not_empty(tmp_path, paper_run, stopped_run) -> None:
    from besselnav.plots.comparison import comparison_figure
    from besselnav.plots.sweep import sweep_figure
    from besselnav.plots.trajectory import run_figure, timeseries_figure, trajectory_figure

    figures = {
        "run.png": run_figure(stopped_run, "Fig. 4"),
        "trajectory.png": trajectory_figure(paper_run),
        "timeseries.svg": timeseries_figure(paper_run),
        "sweep.png": sweep_figure(synthetic_sweep(1000)),
        "compare.png": comparison_figure(synthetic_comparison()),
    }
    for name, figure in figures.items():
        figure.savefig(tmp_path / name)
        assert (tmp_path / name).stat().st_size > 10_000


def test_gif_keeps_its_text_and_legend_off_the_scene(tmp_path, paper_run) -> None:
    from PIL import Image

    from besselnav.plots import animation

    made: list[Figure] = []
    real = animation.Figure

    def keep(*args, **kwargs):
        made.append(real(*args, **kwargs))
        return made[-1]

    animation.Figure = keep  # type: ignore[misc]
    try:
        animation.write_gif(paper_run, tmp_path / "run.gif", frames=6)
    finally:
        animation.Figure = real  # type: ignore[misc]
    with Image.open(tmp_path / "run.gif") as gif:
        assert gif.n_frames == 6
    (fig,) = made
    scene = fig.axes[0].get_window_extent()
    renderer = fig.canvas.get_renderer()
    assert fig.legends, "the GIF has a legend"
    assert not fig.legends[0].get_window_extent(renderer).overlaps(scene)
    for text in fig.texts:
        text.set_text("t = 99999.9 s   switches 1/1   SWITCH 1: u1 x -5")
        assert not text.get_window_extent(renderer).overlaps(scene)


# -- what a reader needs (issue #30) ---------------------------------------------------------


def test_the_paper_figures_read_u1_in_mm_per_s_headings_as_theta_and_name_the_obstacle(
    paper_run,
) -> None:
    from besselnav.plots.trajectory import run_figure
    from besselnav.studies.paper import OBSTACLE_NOTE

    fig = run_figure(paper_run, "Fig. 5 (exact)", note=OBSTACLE_NOTE)
    fig.canvas.draw()
    u1, heading = fig.axes[1], fig.axes[2]
    assert u1.get_ylabel() == "u1 [mm/s]"
    # The paper's forward speed peaks at 7.8 mm/s: ticks in mm/s, no "1e-3" offset above them.
    assert u1.yaxis.get_offset_text().get_text() == ""
    low, high = u1.get_ylim()
    assert 5.0 < max(-low, high) < 20.0
    assert heading.get_ylabel().startswith("θ [rad]") and "theta" not in heading.get_ylabel()
    assert OBSTACLE_NOTE in [text.get_text() for text in fig.texts]
    assert "besselnav's choice" in OBSTACLE_NOTE and "paper" in OBSTACLE_NOTE


def test_readable_units_put_the_peak_at_a_tenth_or_more() -> None:
    from besselnav.plots.trajectory import readable

    for values, label, scale in (
        (np.array([0.5, -2.0]), "u1 [m/s]", 1.0),
        (np.array([0.0038, -0.0078]), "u1 [mm/s]", 1e-3),
        (np.array([0.05]), "u1 [mm/s]", 1e-3),
        (np.array([2e-5]), "u1 [µm/s]", 1e-6),
        (np.zeros(3), "u1 [m/s]", 1.0),
    ):
        shown, name = readable("u1", values, "m/s")
        assert name == label and np.allclose(shown, values / scale)


def test_bessel_and_polynomial_lines_of_the_comparison_differ_in_style() -> None:
    from besselnav.plots.comparison import comparison_figure

    fig = comparison_figure(synthetic_comparison())
    lines = {line.get_label(): line for line in fig.axes[0].get_lines()}
    bessel, polynomial = lines["bessel, start 3 m"], lines["polynomial, start 3 m"]
    assert bessel.get_linestyle() != polynomial.get_linestyle()
    assert bessel.get_markerfacecolor() == "none" != polynomial.get_markerfacecolor()
    assert bessel.get_markersize() > polynomial.get_markersize()  # the filled one shows inside
    assert fig.axes[0].get_xlabel() == "start heading θ0 [rad]"


def synthetic_bench() -> dict:
    """A benchmark's results as the figures read them: two controllers on random circles, one
    succeeding everywhere (markers at 100 %), and two gallery worlds with their paths."""
    runs = []
    for case, density in enumerate((0.05, 0.1, 0.2)):
        for controller, status in (("bessel-planned", "success"), ("dwa", "collision")):
            runs.append(
                {
                    "suite": "random-circles",
                    "case": case,
                    "controller": controller,
                    "status": status,
                    "density": density,
                    "path_ratio": 1.1,
                }
            )
    worlds, paths = [], []
    for case in range(2):
        regions = [{"shape": "circle", "x": 2.0 + k, "y": 0.3 * k, "radius": 0.4} for k in range(4)]
        worlds.append(
            {
                "suite": "random-circles",
                "case": case,
                "name": f"w{case}",
                "bounds": [-1.0, 7.0, -3.0, 3.0],
                "regions": regions,
                "start": [0.0, 0.0, 0.0],
                "goal": [6.0, 0.0],
            }
        )
        for controller in ("bessel-planned", "dwa"):
            x = np.linspace(0.0, 6.0, 50)
            paths.append(
                {
                    "suite": "random-circles",
                    "case": case,
                    "controller": controller,
                    "status": "success",
                    "path": [x.tolist(), np.sin(x).tolist()],
                }
            )
    settings = {"controllers": ["bessel-planned", "dwa"]}
    return {"settings": settings, "runs": runs, "_gallery": {"worlds": worlds, "paths": paths}}


def test_success_markers_at_100_percent_are_whole() -> None:
    from besselnav.plots.bench import success_by_density_figure

    fig = success_by_density_figure(synthetic_bench())
    fig.canvas.draw()
    (ax,) = fig.axes[:1]
    top = ax.get_ylim()[1]
    pixels_per_unit = ax.bbox.height / (top - ax.get_ylim()[0])
    whole = [line for line in ax.get_lines() if max(line.get_ydata()) == 100.0]
    assert whole  # bessel-planned succeeded everywhere
    for line in whole:
        radius = 0.5 * line.get_markersize() * fig.dpi / 72.0 + line.get_markeredgewidth()
        assert top - 100.0 >= radius / pixels_per_unit, line.get_label()


def test_the_gallery_has_axes_in_metres_and_legends_off_the_worlds() -> None:
    from besselnav.plots.bench import gallery_figure

    fig = gallery_figure(synthetic_bench())
    fig.canvas.draw()
    shown = [ax for ax in fig.axes if ax.axison]
    assert len(shown) == 2
    renderer = fig.canvas.get_renderer()
    for ax in shown:
        assert (ax.get_xlabel(), ax.get_ylabel()) == ("x [m]", "y [m]")
        legend = ax.get_legend()
        assert legend is not None and len(legend.get_texts()) == 2
        box, world = legend.get_window_extent(renderer), ax.get_window_extent(renderer)
        assert box.y1 <= world.y0  # under the world, covering none of it
        for other in shown:  # nor another panel
            assert not box.overlaps(other.get_window_extent(renderer))


def test_every_benchmark_controller_has_its_own_colour_and_style() -> None:
    from besselnav.bench.controllers import CONTROLLERS
    from besselnav.plots.bench import COLOURS, STYLES

    # Every registered one, the variants too (before, two variants fell to one black).
    names = list(CONTROLLERS)
    assert set(names) <= set(COLOURS) and set(names) <= set(STYLES)
    assert len({COLOURS[name] for name in names}) == len(names)


def synthetic_study(kinds: tuple[str, ...]):
    """A disturbance study's records: two variants, one seed, one run of the re-fit ending
    ``precision_lost`` 191 m from the goal."""
    from besselnav.studies.disturbance import (
        VARIANTS,
        DisturbanceStudy,
        StudyRun,
    )
    from besselnav.studies.disturbance_records import KINDS

    scenario = paper_scenario("bessel", "analytic")
    variants = VARIANTS[:2]

    def run(kind: str, size: float, variant, distance: float, status: str) -> StudyRun:
        return StudyRun(
            kind,
            size,
            variant.feedback,
            variant.heading_filter,
            0,
            status,
            distance,
            distance,
            0.0,
            99000.0,
            5_000_000,
            1,
            0,
            3.0,
        )

    sizes = {kind: KINDS[kind].default_sizes[:3] for kind in kinds}
    runs = [
        run(kind, size, v, 0.01 + size, "converged")
        for kind in kinds
        for size in sizes[kind]
        for v in variants
    ]
    runs[-1] = dataclasses.replace(runs[-1], status="precision_lost", final_distance=191.0)
    return DisturbanceStudy(
        scenario=scenario,
        sizes=sizes,
        variants=variants,
        seeds=(0,),
        position_sensor=__import__(
            "besselnav.studies.disturbance"
        ).studies.disturbance.DEFAULT_POSITION_SENSOR,
        refit_tolerance=0.08,
        kick_time=49500.0,
        undisturbed=tuple(run("none", 0.0, v, 1e-4, "converged") for v in variants),
        runs=tuple(runs),
    )


@pytest.mark.parametrize("kinds", [("kick", "drift", "heading"), ("kick", "drift"), ("kick",)])
def test_the_study_figure_has_no_empty_panel_and_marks_odd_ends_apart(kinds) -> None:
    from besselnav.plots.disturbance import disturbance_figure

    fig = disturbance_figure(synthetic_study(kinds))
    panels = [ax for ax in fig.axes if ax.axison]
    assert sorted(ax.get_title() for ax in panels) == sorted(kinds)
    for ax in fig.axes:
        if not ax.axison:  # a spare place of the grid holds the legend, not an empty panel
            assert ax.get_legend() is not None
    for ax in panels:
        assert all(len(line.get_xdata()) for line in ax.get_lines() if line.get_label()[0] != "_")
        # Filled circles are the medians; the mark of an odd end is another shape.
        open_circles = [
            line
            for line in ax.get_lines()
            if line.get_marker() == "o" and line.get_markerfacecolor() == "none"
        ]
        assert open_circles == []
    marked = [
        line
        for ax in panels
        for line in ax.get_lines()
        if line.get_marker() == "s" and len(line.get_xdata())
    ]
    assert len(marked) == 1  # the precision_lost run's point
