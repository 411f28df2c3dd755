"""The planner's map made canonical as it grows (planning/canonical.py's CanonicalMap): after
every addition, the canonical writing of everything added so far, against a brute force."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from besselnav.core.obstacles import Circle, Polygon, Wall
from besselnav.planning.canonical import CanonicalMap, canonical_regions
from helpers import examples

# Small integer circles: many duplicates, circles nested in others, internal tangency exact
# (3-4-5 offsets, whose hypot is exact), so that every branch of the rule is met.
circles = st.builds(
    Circle,
    st.integers(0, 6).map(float),
    st.integers(0, 6).map(float),
    st.integers(1, 7).map(float),
)
square = Polygon([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)], margin=0.5)
far_square = Polygon([(20.0, 20.0), (21.0, 20.0), (21.0, 21.0), (20.0, 21.0)], margin=0.5)
wall = Wall((0.0, -30.0), (0.0, 1.0), margin=0.2)
extras = st.sampled_from([square, far_square, wall])
batches = st.lists(st.lists(st.one_of(circles, circles, circles, extras), max_size=8), max_size=6)


def brute_force(regions: list) -> tuple:
    """The canonical writing by its definition (planning/canonical.py's docstring), pair by
    pair: the first of each duplicate kept, circles inside another dropped, the rest sorted."""
    unique: list[Circle] = []
    for r in regions:
        if isinstance(r, Circle) and all(
            (c.x, c.y, c.radius) != (r.x, r.y, r.radius) for c in unique
        ):
            unique.append(r)
    kept = [
        c
        for i, c in enumerate(unique)
        if not any(
            math.hypot(c.x - d.x, c.y - d.y) + c.radius <= d.radius
            for j, d in enumerate(unique)
            if j != i
        )
    ]
    kept.sort(key=lambda c: (c.x, c.y, c.radius))
    polygons = [p for p in (square, far_square) if any(r is p for r in regions)]
    polygons = [
        p
        for p in sorted(polygons, key=lambda p: tuple(p.vertices[0]))
        if not any(
            all(math.hypot(x - c.x, y - c.y) <= c.radius - p.margin for x, y in p.vertices)
            for c in kept
        )
    ]
    walls = [wall] if any(r is wall for r in regions) else []
    return (*kept, *polygons, *walls)


@given(batches)
@settings(max_examples=examples(60), deadline=None)
def test_the_map_grown_batch_by_batch_is_the_whole_map_s_canonical_writing(groups) -> None:
    grown = CanonicalMap()
    given_so_far: list = []
    for group in groups:
        given_so_far += group
        writing = grown.add(group)
        expected = brute_force(given_so_far)
        ids = [id(r) for r in writing]  # the objects given, none rebuilt (the module docstring)
        assert ids == [id(r) for r in expected]
        assert ids == [id(r) for r in canonical_regions(given_so_far)]
        assert ids == [id(r) for r in grown.regions]


def test_a_circle_hidden_by_one_that_is_hidden_later_stays_hidden() -> None:
    small, middle, large = Circle(0.0, 0.0, 1.0), Circle(0.0, 0.0, 2.0), Circle(0.0, 0.0, 3.0)
    grown = CanonicalMap([middle, small])
    assert grown.regions == (middle,)
    assert grown.add([large]) == (large,)
    # Internally tangent (3-4-5): |c1 - c2| + r1 = r2 exactly, inside by the rule's "<=".
    assert grown.add([Circle(3.0, 4.0, 8.0)]) == (Circle(3.0, 4.0, 8.0),)
