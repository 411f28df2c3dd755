"""``besselnav explore``'s page in headless Chromium (Debian's ``chromium``, driven by Playwright
with its executable path; Playwright's own browser download is not used): drag a circle across
the path and see the status, the number of switches and the path become what
``besselnav.simulate`` gives for the scene the page then saves; load the saved scene again and
see the same run; download the plane's figure; write a screenshot (``explore.png`` in the test's
``tmp_path``).

Skipped, saying why, without Playwright (``pip install -e '.[test]'``) or without a
Chromium (``apt-get install chromium``; or name one in ``BESSELNAV_CHROMIUM``).
"""

from __future__ import annotations

import os
import re
import shutil
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import besselnav
from besselnav.explore import ExploreServer, scene

playwright_api = pytest.importorskip(
    "playwright.sync_api",
    reason="the browser test needs Playwright: pip install -e '.[test]'",
)

ROOT = Path(__file__).resolve().parents[1]


def _chromium() -> str | None:
    given = os.environ.get("BESSELNAV_CHROMIUM")
    if given:
        return given
    for name in ("chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    return None


CHROMIUM = _chromium()
pytestmark = pytest.mark.skipif(
    CHROMIUM is None,
    reason="no Chromium on this machine (apt-get install chromium, or set BESSELNAV_CHROMIUM); "
    "Playwright's own browser download is not used",
)

#: The paper's scene with its circle off the path: no switch until it is dragged onto it.
OFF_PATH = (2.6, -1.2)
ON_PATH = (0.3, -1.2)  # where the paper's example has it, across the exact controller's path


@pytest.fixture
def explorer(tmp_path: Path) -> Iterator[ExploreServer]:
    data = besselnav.load_scenario(ROOT / "examples" / "paper.toml").to_dict()
    data["obstacles"][0].update(x=OFF_PATH[0], y=OFF_PATH[1])
    data["name"] = "circle-off-path"
    running = ExploreServer(scene.parse_scene(data))
    thread = threading.Thread(target=running.serve_forever, args=(0.02,), daemon=True)
    thread.start()
    yield running
    running.shutdown()
    running.server_close()
    thread.join(timeout=10)


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    """One Chromium for the module's tests (its start is most of a test's time)."""
    with playwright_api.sync_playwright() as driver:
        # --no-sandbox: CI runs as root, where Chromium's sandbox refuses to start.
        launched = driver.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        yield launched
        launched.close()


@pytest.fixture
def page(browser: Any, explorer: ExploreServer) -> Iterator[Any]:
    context = browser.new_context(accept_downloads=True, viewport={"width": 1400, "height": 950})
    opened = context.new_page()
    errors: list[str] = []
    opened.on("pageerror", lambda error: errors.append(str(error)))
    # The browser logs each refused request (a 400 the test asks for) as an error too.
    refused = "Failed to load resource: the server responded with a status of 400"
    opened.on(
        "console",
        lambda message: (
            errors.append(message.text)
            if message.type == "error" and not message.text.startswith(refused)
            else None
        ),
    )
    opened.goto(explorer.url)
    settled(opened)
    yield opened
    context.close()
    assert errors == []


def settled(page: Any) -> None:
    """Wait until the page's newest edit is answered (it sets ``data-state`` on its body)."""
    page.wait_for_selector("body[data-state=idle], body[data-state=error]", timeout=60_000)


def shown_path(page: Any) -> np.ndarray:
    points = page.get_attribute("#path", "points")
    return np.array([[float(v) for v in p.split(",")] for p in points.split()])


def pixel(page: Any, x: float, y: float) -> tuple[float, float]:
    """Where the world point ``(x, y)`` (m) is on the screen: the plane's transform, read."""
    transform = page.get_attribute("#world-layer", "transform")
    s, _, _, _, tx, ty = (float(v) for v in re.findall(r"[-+0-9.e]+", transform))
    box = page.locator("#world").bounding_box()
    return box["x"] + s * x + tx, box["y"] - s * y + ty


def save(page: Any, path: Path) -> besselnav.Scenario:
    with page.expect_download() as download:
        page.click("#save-scene")
    download.value.save_as(path)
    return besselnav.load_scenario(path)


def test_drag_a_circle_across_the_path_save_and_load(page: Any, tmp_path: Path) -> None:
    assert page.text_content("#status") == "converged"
    assert page.text_content("#switches") == "0"
    before = shown_path(page)

    # Drag the circle by its body onto the path, in steps, as a hand would.
    start = pixel(page, *OFF_PATH)
    end = pixel(page, *ON_PATH)
    page.mouse.move(*start)
    page.mouse.down()
    page.mouse.move(*end, steps=12)
    page.mouse.up()
    settled(page)

    saved = save(page, tmp_path / "dragged.toml")
    circle = saved.regions[0]
    assert isinstance(circle, besselnav.Circle)
    # Dragged to within a few pixels of where it was meant to go.
    assert np.hypot(circle.x - ON_PATH[0], circle.y - ON_PATH[1]) < 0.05
    expected = besselnav.simulate(saved)
    assert expected.switches >= 1  # across the path now
    assert page.text_content("#status") == expected.status
    assert page.text_content("#switches") == str(expected.switches)
    after = shown_path(page)
    np.testing.assert_allclose(after, np.column_stack([expected.x, expected.y]), rtol=0, atol=1e-12)
    assert after.shape != before.shape or not np.allclose(after, before)
    assert page.locator("circle.switch").count() == expected.switches

    # A fresh page starts from the server's scene; loading the saved file brings the run back.
    page.reload()
    settled(page)
    assert page.text_content("#switches") == "0"
    page.set_input_files("#load-file", str(tmp_path / "dragged.toml"))
    settled(page)
    assert page.text_content("#scene-name") == "circle-off-path"  # the file's name key
    assert page.text_content("#switches") == str(expected.switches)
    np.testing.assert_allclose(shown_path(page), after, rtol=0, atol=0)

    # The plane's figure, as PNG, and the page itself as the test's artefact.
    with page.expect_download() as download:
        page.click("#world-png")
    figure = tmp_path / "plane.png"
    download.value.save_as(figure)
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    page.screenshot(path=str(tmp_path / "explore.png"), full_page=True)


def test_a_bad_edit_shows_the_scenario_files_message(page: Any, tmp_path: Path) -> None:
    good = save(page, tmp_path / "good.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text(scene.scenario_toml(good).replace("a = -0.0001", "a = 0.5"), encoding="utf-8")
    with pytest.raises(besselnav.ScenarioError) as raised:
        besselnav.load_scenario(bad)
    page.fill("input[name=a]", "0.5")
    settled(page)
    message = page.text_content("#message")
    assert message == str(raised.value).replace(str(bad), "request", 1)
    assert page.is_visible("#message")
    # The last good run stays drawn, marked stale; a good value clears the message.
    assert page.get_attribute("#run", "class") == "stale"
    page.fill("input[name=a]", "-0.0001")
    settled(page)
    assert not page.is_visible("#message")
    assert page.text_content("#switches") == "0"


def test_the_timing_control_drives_the_path_as_fast_as_the_limits_allow(
    page: Any, tmp_path: Path
) -> None:
    before = shown_path(page)
    page.select_option("select[name=timing]", "time-optimal")
    settled(page)
    # Without a limit the scene is refused with the scenario file's message, naming the key.
    assert "controller.timing: 'time-optimal' needs a speed or turn-rate limit" in (
        page.text_content("#message") or ""
    )
    for name, value in (("max_speed", "2"), ("max_acceleration", "4"), ("max_turn_rate", "3")):
        page.fill(f"input[name={name}]", value)
    settled(page)
    assert not page.is_visible("#message")
    saved = save(page, tmp_path / "fast.toml")
    assert saved.timing == "time-optimal" and saved.limits.max_speed == 2.0
    expected = besselnav.simulate(saved)
    assert expected.final_t < 10.0  # the paper's law takes 99,000 s on this scene
    after = shown_path(page)
    np.testing.assert_allclose(after, np.column_stack([expected.x, expected.y]), rtol=0, atol=1e-12)
    # The same path (it depends on the heading alone), sampled on another time axis.
    assert after.shape == before.shape and not np.allclose(after, before)
    page.screenshot(path=str(tmp_path / "explore-timing.png"), full_page=True)
    # Clearing the limits leaves no empty [robot.limits] behind.
    page.select_option("select[name=timing]", "exponential")
    for name in ("max_speed", "max_acceleration", "max_turn_rate"):
        page.fill(f"input[name={name}]", "")
    settled(page)
    assert not save(page, tmp_path / "slow.toml").limits.any
