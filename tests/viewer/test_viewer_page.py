"""The run's page in a real browser: it loads offline and shows the run's numbers."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

#: The test run's steps (conftest.STEPS).
STEPS = 40
Opened = Any

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def test_loads_from_a_file_url_without_errors_or_requests(opened: Opened) -> None:
    opened.page.wait_for_timeout(300)
    assert opened.errors == []
    # the page itself is the only thing fetched: no CDN, no font, no data file
    assert opened.requests == [opened.url]
    assert opened.page.evaluate("window.terracover.frames") == STEPS + 1


@pytest.mark.parametrize("frame", [0, 1, 17, STEPS])
def test_drawn_positions_match_the_trajectory(
    opened: Opened, trajectory: dict[str, np.ndarray], frame: int
) -> None:
    got = opened.page.evaluate(f"window.terracover.positions({frame})")
    step = got["step"]
    assert got["frame"] == frame
    want = np.column_stack([trajectory["x"][step], trajectory["y"][step]])
    np.testing.assert_allclose(np.array(got["data"]), want, atol=1e-6)  # float32 data
    np.testing.assert_allclose(np.array(got["drawn"]), want, atol=1e-6)  # what the canvas drew


def test_moving_the_slider_moves_the_robots(
    opened: Opened, trajectory: dict[str, np.ndarray]
) -> None:
    page = opened.page
    before = page.evaluate("window.terracover.positions()")["drawn"]
    page.eval_on_selector(
        "#slider", "el => { el.value = '30'; el.dispatchEvent(new Event('input')); }"
    )
    after = page.evaluate("window.terracover.positions()")
    assert after["frame"] == 30
    assert not np.allclose(before, after["drawn"])
    want = np.column_stack([trajectory["x"][30], trajectory["y"][30]])
    np.testing.assert_allclose(np.array(after["drawn"]), want, atol=1e-6)
    # keyboard: one step forward, ten back
    page.keyboard.press("ArrowRight")
    assert page.evaluate("window.terracover.frame()") == 31
    page.keyboard.press("Shift+ArrowLeft")
    assert page.evaluate("window.terracover.frame()") == 21
    assert page.eval_on_selector("#slider", "el => el.value") == "21"


@pytest.mark.parametrize(("frame", "robot"), [(10, 0), (25, 7)])
def test_hover_shows_the_robots_numbers(
    opened: Opened, trajectory: dict[str, np.ndarray], frame: int, robot: int
) -> None:
    page = opened.page
    page.evaluate(f"window.terracover.setFrame({frame})")
    x, y = page.evaluate(f"window.terracover.robotOnPage({robot})")
    page.mouse.move(x, y)
    info = page.locator("#info")
    assert info.get_attribute("data-robot") == str(robot)
    assert page.inner_text("#info-species") == trajectory["species"][frame, robot]
    assert float(page.inner_text("#info-h")) == pytest.approx(
        trajectory["h"][frame, robot], abs=1e-5
    )
    speed = np.hypot(trajectory["ux"][frame, robot], trajectory["uy"][frame, robot])
    assert float(page.inner_text("#info-u")) == pytest.approx(speed, abs=1e-5)
    assert page.inner_text("#info-flags") != ""
    assert opened.errors == []


def test_play_advances_and_zoom_keeps_positions_true(
    opened: Opened, trajectory: dict[str, np.ndarray]
) -> None:
    page = opened.page
    page.evaluate("window.terracover.setFrame(0)")
    page.select_option("#speed", "10")
    page.click("#play")
    page.wait_for_function("() => window.terracover.frame() > 5")
    page.click("#play")
    box = page.locator("#arena").bounding_box()
    page.mouse.move(box["x"] + box["width"] / 3, box["y"] + box["height"] / 2)
    page.mouse.wheel(0, -400)  # zoom in about the pointer
    page.mouse.move(box["x"] + 20, box["y"] + 20)
    got = page.evaluate("window.terracover.positions(12)")
    want = np.column_stack([trajectory["x"][12], trajectory["y"][12]])
    np.testing.assert_allclose(np.array(got["drawn"]), want, atol=1e-6)
    assert opened.errors == []


def test_keys_and_a_click_pin_a_robot(opened: Opened) -> None:
    page = opened.page
    page.keyboard.press("End")
    assert page.evaluate("window.terracover.frame()") == STEPS
    page.keyboard.press("Home")
    assert page.evaluate("window.terracover.frame()") == 0
    page.keyboard.press(" ")
    page.wait_for_function("() => window.terracover.frame() > 0")
    page.keyboard.press(" ")
    stopped = page.evaluate("window.terracover.frame()")
    page.wait_for_timeout(200)
    assert page.evaluate("window.terracover.frame()") == stopped
    x, y = page.evaluate("window.terracover.robotOnPage(3)")
    page.mouse.click(x, y)
    page.mouse.move(5, 5)  # away from every robot: the pinned one stays shown
    assert page.get_attribute("#info", "data-robot") == "3"
    page.keyboard.press("Escape")
    assert page.get_attribute("#info", "data-robot") == ""
    assert opened.errors == []
