"""The benchmark's figures: success by density, path-ratio distributions, a gallery of paths.

Loaded only by the command line (matplotlib stays out of the numerical core).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import EllipseCollection, PatchCollection, PolyCollection
from matplotlib.patches import Polygon as PolygonPatch

from ..bench.runner import GALLERY_POINTS

#: One colour per controller, the same in every figure.
COLOURS = {
    "bessel": "#1f77b4",
    "bessel-guarded": "#17becf",
    "bessel-planned": "#9467bd",
    "bessel-lidar": "#393b79",
    "polar": "#7f7f7f",
    "polar-cbf": "#2ca02c",
    "dwa": "#d62728",
    "mppi": "#ff7f0e",
    "mppi-planned": "#8c564b",
    "rpp": "#e377c2",
    "dwa-planned": "#bcbd22",
    # The paper's timing variants: their controller's colour, lighter.
    "bessel-planned-exponential": "#c5b0d5",
    "bessel-guarded-exponential": "#9edae5",
}


#: One marker and line style per controller, so that controllers with the same values (bessel
#: and bessel-guarded often are) stay visible on top of each other.
STYLES = {
    "bessel": ("o", "-"),
    "bessel-guarded": ("s", "--"),
    "bessel-planned": ("D", "-"),
    "bessel-lidar": ("d", "--"),
    "polar": ("v", "-"),
    "polar-cbf": ("^", "-"),
    "dwa": ("o", "-"),
    "mppi": ("P", "-"),
    "mppi-planned": ("X", "--"),
    "rpp": ("<", "-"),
    "dwa-planned": (">", "--"),
    "bessel-planned-exponential": ("D", ":"),
    "bessel-guarded-exponential": ("s", ":"),
}


def _colour(name: str) -> str:
    return COLOURS.get(name, "#000000")


#: Room above 100 % on the success axis, as a share of the axis: a marker at 100 % stays whole.
SUCCESS_HEADROOM = 0.06


def success_by_density_figure(results: dict[str, Any]) -> Any:
    """Share of successes against the world's density, one panel per suite with densities."""
    runs = [r for r in results["runs"] if r.get("density") is not None]
    suites = list(dict.fromkeys(r["suite"] for r in runs))
    controllers = results["settings"]["controllers"]
    figure, axes = plt.subplots(
        1, max(1, len(suites)), figsize=(4.2 * max(1, len(suites)), 3.4), squeeze=False
    )
    for ax, suite in zip(axes[0], suites, strict=False):
        densities = sorted({r["density"] for r in runs if r["suite"] == suite})
        for controller in controllers:
            shares, counts = [], []
            for density in densities:
                mine = [
                    r
                    for r in runs
                    if r["suite"] == suite
                    and r["controller"] == controller
                    and r["density"] == density
                ]
                counts.append(len(mine))
                shares.append(sum(r["status"] == "success" for r in mine) / max(1, len(mine)))
            marker, line = STYLES.get(controller, ("o", "-"))
            ax.plot(
                [100 * d for d in densities],
                [100 * s for s in shares],
                marker=marker,
                ls=line,
                markerfacecolor="none" if line == "--" else _colour(controller),
                color=_colour(controller),
                label=controller,
            )
        ax.set_title(f"{suite} ({sum(counts)} runs per controller)", fontsize=10)
        ax.set_xlabel("density [% of area or of grid cells]")
        # Symmetric room below 0 and above 100 %, enough for a whole marker at either end.
        pad = 100 * SUCCESS_HEADROOM / (1 - 2 * SUCCESS_HEADROOM)
        ax.set_ylim(-pad, 100 + pad)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("success [%]")
    axes[0][-1].legend(fontsize=8, loc="center left", bbox_to_anchor=(1.02, 0.5))
    figure.tight_layout()
    return figure


def success_by_density(results: dict[str, Any], path: Path) -> None:
    """Write :func:`success_by_density_figure` to ``path``."""
    _save(success_by_density_figure(results), path)


def _save(figure: Any, path: Path) -> None:
    figure.savefig(path, dpi=110)
    plt.close(figure)


def _ratio_boxes(results: dict[str, Any], key: str, ylabel: str, marks: tuple[float, ...]) -> Any:
    """Distributions of the ratio ``key`` of successful runs, per suite and controller, with a
    dotted line at each of ``marks`` (the y label says what they are)."""
    runs = [r for r in results["runs"] if r.get(key) is not None]
    suites = list(dict.fromkeys(r["suite"] for r in results["runs"]))
    controllers = results["settings"]["controllers"]
    width = 4.2 if len(controllers) <= 4 else 0.9 * len(controllers)  # room for the labels
    figure, axes = plt.subplots(
        1, max(1, len(suites)), figsize=(width * max(1, len(suites)), 3.6), squeeze=False
    )
    for ax, suite in zip(axes[0], suites, strict=False):
        data, labels, colours = [], [], []
        for controller in controllers:
            values = [r[key] for r in runs if r["suite"] == suite and r["controller"] == controller]
            data.append(values if values else [math.nan])
            name = controller.replace("-", "-\n")  # bessel-\nguarded: no label runs into the next
            labels.append(f"{name}\n(n={len(values)})")
            colours.append(_colour(controller))
        parts = ax.boxplot(data, showfliers=True, patch_artist=True, widths=0.6)
        for patch, colour in zip(parts["boxes"], colours, strict=True):
            patch.set_facecolor(colour)
            patch.set_alpha(0.5)
        ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=8)
        for value in marks:
            ax.axhline(value, color="black", lw=0.8, ls=":")
        ax.set_ylim(bottom=0.95)
        ax.set_title(f"{suite}: successful runs", fontsize=10)
        ax.grid(alpha=0.3, axis="y")
    axes[0][0].set_ylabel(ylabel)
    figure.tight_layout()
    return figure


def path_ratios(results: dict[str, Any], path: Path) -> None:
    """Distributions of the path ratio of successful runs, per suite and controller."""
    _save(
        _ratio_boxes(results, "path_ratio", "path length / shortest path", (1.0,)),
        path,
    )


def time_ratios(results: dict[str, Any], path: Path) -> None:
    """Distributions of the time ratio of successful runs (time to goal over the shortest path
    at the speed limit), per suite and controller; the score is full below 2."""
    _save(
        _ratio_boxes(
            results,
            "time_ratio",
            "time to goal / optimal time\n(1: the shortest path at full speed;\n"
            "full score below 2)",
            (1.0, 2.0),
        ),
        path,
    )


def _half_plane(wall: dict[str, Any], bounds: list[float]) -> np.ndarray:
    """The part of a wall's region (``(x - point) . normal < margin``) inside a box around
    ``bounds``, as a polygon (the box clipped by one line, Sutherland-Hodgman)."""
    x0, x1, y0, y1 = bounds
    pad = 10.0 * max(x1 - x0, y1 - y0)
    box = [(x0 - pad, y0 - pad), (x1 + pad, y0 - pad), (x1 + pad, y1 + pad), (x0 - pad, y1 + pad)]
    point, normal, margin = np.array(wall["point"]), np.array(wall["normal"]), wall["margin"]

    def inside(q: np.ndarray) -> float:
        return float(margin - (q - point) @ normal)  # > 0 inside the region

    out = []
    for a, b in zip(box, box[1:] + box[:1], strict=True):
        qa, qb = np.array(a), np.array(b)
        fa, fb = inside(qa), inside(qb)
        if fa >= 0:
            out.append(qa)
        if (fa >= 0) != (fb >= 0):
            out.append(qa + (qb - qa) * fa / (fa - fb))
    return np.array(out)


#: The grown regions' colours, and the obstacles' within them (where the footprints are drawn).
GROWN = ("#d9d9d9", "#999999")
OBSTACLE = ("#a6a6a6", "#737373")


def _draw_regions(
    ax: Any, regions: list[dict[str, Any]], bounds: list[float], colours: tuple[str, str] = GROWN
) -> None:
    face, edge = colours
    walls = [r for r in regions if r["shape"] == "wall"]
    patches = [PolygonPatch(_half_plane(w, bounds), closed=True) for w in walls]
    if patches:
        ax.add_collection(PatchCollection(patches, facecolor=face, edgecolor=edge))
    circles = [r for r in regions if r["shape"] == "circle"]
    if circles:
        xy = np.array([[c["x"], c["y"]] for c in circles])
        size = np.array([2 * c["radius"] for c in circles])
        ax.add_collection(
            EllipseCollection(
                size,
                size,
                np.zeros(len(size)),
                units="xy",
                offsets=xy,
                offset_transform=ax.transData,
                facecolor=face,
                edgecolor=edge,
                lw=0.3,
            )
        )
    polygons = [
        PolygonPatch(np.array(r["vertices"]), closed=True)
        for r in regions
        if r["shape"] == "polygon"
    ]
    if polygons:
        ax.add_collection(PatchCollection(polygons, facecolor=face, edgecolor=edge))


def _obstacles(regions: list[dict[str, Any]], radius: float) -> list[dict[str, Any]]:
    """The obstacles the grown regions came from: circles and walls shrunk by the robot's
    ``radius`` (m; :func:`besselnav.core.obstacles.shrunk`), polygons as their vertices (the
    gallery draws a polygon's vertices whatever its margin)."""
    out = []
    for region in regions:
        if region["shape"] == "circle" and region["radius"] > radius:
            out.append({**region, "radius": region["radius"] - radius})
        elif region["shape"] == "wall" and region["margin"] >= radius:
            out.append({**region, "margin": region["margin"] - radius})
        elif region["shape"] == "polygon":
            out.append(region)
    return out


#: Time between two footprints drawn along a gallery path, s (the first at the start).
FOOTPRINT_EVERY = 1.0
#: Points of a disc footprint's outline.
DISC_POINTS = 40


def footprint_outline(
    x: float,
    y: float,
    theta: float | None,
    radius: float,
    rectangle: tuple[float, float] | None = None,
) -> np.ndarray:
    """The outline of the robot's footprint at the pose ``(x, y, theta)`` (m, m, rad), shape
    ``(n, 2)``: the rectangle ``(length, width)`` (m) about ``(x, y)``, its length along the
    heading ``theta`` (corners front-left, rear-left, rear-right, front-right), or the disc of
    ``radius`` (m; :data:`DISC_POINTS` points) without a rectangle or without a heading."""
    if rectangle is None or theta is None:
        angles = np.linspace(0.0, 2.0 * math.pi, DISC_POINTS, endpoint=False)
        return np.column_stack([x + radius * np.cos(angles), y + radius * np.sin(angles)])
    half_length, half_width = 0.5 * rectangle[0], 0.5 * rectangle[1]
    body = np.array(
        [
            [half_length, half_width],
            [-half_length, half_width],
            [-half_length, -half_width],
            [half_length, -half_width],
        ]
    )
    c, s = math.cos(theta), math.sin(theta)
    turned: np.ndarray = body @ np.array([[c, s], [-s, c]]) + np.array([x, y])
    return turned


def footprint_poses(run: dict[str, Any], rate: float) -> list[tuple[float, float, float | None]]:
    """The poses along a gallery path at which its footprint is drawn: every
    :data:`FOOTPRINT_EVERY` s of the run from its start, at the path's kept sample nearest each
    (the runner keeps every ``path_step``-th sample, or every ``max(1, (steps + 1) //``
    :data:`besselnav.bench.runner.GALLERY_POINTS` ``)``-th where the run does not say), with its
    heading where the path has one (a third row); none for a run that gives no sample count."""
    path = run["path"]
    kept = len(path[0])
    step = run.get("path_step")
    if step is None:
        if "steps" not in run:
            return []
        step = max(1, (run["steps"] + 1) // GALLERY_POINTS)
    duration = (kept - 1) * step / rate
    headings = path[2] if len(path) > 2 else None
    poses = []
    for count in range(math.floor(duration / FOOTPRINT_EVERY + 1e-9) + 1):
        index = min(kept - 1, round(count * FOOTPRINT_EVERY * rate / step))
        theta = None if headings is None else headings[index]
        poses.append((path[0][index], path[1][index], theta))
    return poses


def _draw_footprints(ax: Any, run: dict[str, Any], settings: dict[str, Any], colour: str) -> None:
    limits = settings.get("limits", {})
    rate, radius = limits.get("rate"), limits.get("robot_radius")
    if rate is None or radius is None:
        return
    shape = settings.get("footprint")
    rectangle = None if shape is None else (shape["length"], shape["width"])
    outlines = [
        footprint_outline(x, y, theta, radius, rectangle)
        for x, y, theta in footprint_poses(run, rate)
    ]
    if outlines:
        ax.add_collection(
            # Outlines only, half transparent: where the robot slows they pile up, and a
            # filled disc would hide the path and the obstacles under it.
            PolyCollection(outlines, facecolor="none", edgecolor=colour, alpha=0.5, lw=0.6)
        )


def gallery_figure(results: dict[str, Any]) -> Any:
    """The first worlds of every suite with every controller's path, in metres: the regions
    grown by the robot's radius (the robot is the point at the path's head) and, darker within
    them, the obstacles they came from; along each path, light in its colour, the robot's
    footprint every :data:`FOOTPRINT_EVERY` s (:func:`footprint_poses`: the disc of the robot's
    radius, or the settings' rectangle turned by the path's heading); each panel's legend
    (controller: status) under it, where it covers nothing."""
    worlds = results["_gallery"]["worlds"]
    paths = results["_gallery"]["paths"]
    columns = min(3, max(1, len(worlds)))
    rows = math.ceil(max(1, len(worlds)) / columns)
    controllers = len(results["settings"]["controllers"])
    legend_rows = math.ceil(controllers / 2)
    # Constrained layout makes room for each panel's legend under it (tight_layout let a long
    # legend run into the next row's titles).
    figure, axes = plt.subplots(
        rows,
        columns,
        figsize=(4.2 * columns, (4.0 + 0.16 * legend_rows) * rows),
        squeeze=False,
        layout="constrained",
    )
    for ax in axes.ravel()[len(worlds) :]:
        ax.axis("off")
    settings = results["settings"]
    radius = settings.get("limits", {}).get("robot_radius")
    for ax, world in zip(axes.ravel(), worlds, strict=False):
        _draw_regions(ax, world["regions"], world["bounds"])
        if radius is not None:  # the obstacles themselves, which the footprints meet
            _draw_regions(ax, _obstacles(world["regions"], radius), world["bounds"], OBSTACLE)
        for run in paths:
            if run["suite"] == world["suite"] and run["case"] == world["case"]:
                _draw_footprints(ax, run, settings, _colour(run["controller"]))
                x, y = run["path"][:2]
                ax.plot(
                    x,
                    y,
                    color=_colour(run["controller"]),
                    lw=1.2,
                    label=f"{run['controller']}: {run['status']}",
                )
        # On top of the paths, and whole where they lie on the world's edge.
        ax.plot(*world["start"][:2], "k^", ms=7, zorder=5, clip_on=False)
        ax.plot(*world["goal"][:2], "k*", ms=10, zorder=5, clip_on=False)
        x0, x1, y0, y1 = world["bounds"]
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]", fontsize=8, labelpad=1)
        ax.set_ylabel("y [m]", fontsize=8, labelpad=1)
        ax.tick_params(labelsize=7)
        ax.set_title(f"{world['suite']} #{world['case']}: {world['name']}", fontsize=9)
        # Under the panel, outside the world: a legend inside covered regions and paths.
        ax.legend(
            fontsize=7,
            loc="upper center",
            bbox_to_anchor=(0.5, -0.13),
            ncol=2,
            frameon=False,
            handlelength=1.5,
            columnspacing=1.0,
        )
    every = f"{FOOTPRINT_EVERY:g} s"
    shape = settings.get("footprint")
    turned = any(len(run["path"]) > 2 for run in paths)  # the paths give their headings
    body = (
        f"its {shape['length']:g} x {shape['width']:g} m footprint"
        if shape is not None and turned
        else "the disc of its radius"
    )
    title = (
        "Obstacles (dark) and the regions grown by the robot's radius (light); ^ start, * goal\n"
        f"the robot's path, and {body} every {every}"
    )
    if settings.get("plant", "kinematic") != "kinematic":  # a physics robot (docs/physics.md)
        title = (
            "Obstacles (dark) and the regions grown by the robot's radius (light); ^ start, "
            f"* goal\nthe paths of the {settings['robot']}'s centre, the disc of the robot's "
            f"radius every {every} (its body collides)"
        )
    figure.suptitle(title, fontsize=9)
    return figure


def gallery(results: dict[str, Any], path: Path) -> None:
    """Write :func:`gallery_figure` to ``path`` (nothing without worlds to show)."""
    if results["_gallery"]["worlds"]:
        _save(gallery_figure(results), path)


#: The figures, by file name, in the order they are written.
FIGURES = (
    ("success_by_density.png", success_by_density),
    ("path_ratio.png", path_ratios),
    ("time_ratio.png", time_ratios),
    ("gallery.png", gallery),
)


def applies(name: str, results: dict[str, Any]) -> bool:
    """Whether figure ``name`` has anything to show for ``results``."""
    if name == "success_by_density.png":
        return any(r.get("density") is not None for r in results["runs"])
    if name == "gallery.png":
        return bool(results["_gallery"]["worlds"])
    return bool(results["runs"])
