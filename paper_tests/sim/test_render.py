"""The gameplay window (§4.2, Fig. 5) and the 84 x 84 frame the network sees.

Every element of Fig. 5 is told apart by its colour alone, so each test looks for an element's
exact ``config`` colour: present when the element is in view, absent when it is not.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest

from shipcolav.sim import config
from shipcolav.sim.render import Renderer

NM = config.NM
SIZE = config.OBS_SIZE
CENTRE = SIZE // 2

# Own ship 6 nm south of the meeting point heading north, waypoint 6 nm north of it (§4.1).
OWN = (-6 * NM, 0.0, 0.0)
WAYPOINT = (6 * NM, 0.0)
ALL_COLOURS = {
    config.COLOUR_SEA,
    config.COLOUR_R,
    config.COLOUR_r,
    config.COLOUR_WAYPOINT_LINE,
    config.COLOUR_DOMAIN,
    config.COLOUR_BUMPER,
    config.COLOUR_TARGET,
    config.COLOUR_OWN,
}


@pytest.fixture(scope="module")
def renderer() -> Iterator[Renderer]:
    r = Renderer(SIZE)
    yield r
    r.close()


def mask(frame: np.ndarray, colour: tuple[int, int, int]) -> np.ndarray:
    """Boolean (H, W) map of the pixels that have exactly ``colour``."""
    return np.all(frame == np.array(colour, dtype=np.uint8), axis=-1)


def centroid(m: np.ndarray) -> tuple[float, float]:
    """(row, column) mean of a non-empty boolean map."""
    rows, cols = np.nonzero(m)
    assert rows.size > 0, "element not drawn"
    return float(rows.mean()), float(cols.mean())


def offset(own: tuple[float, float, float], distance: float, bearing: float) -> tuple[float, float]:
    """World point ``distance`` metres from the own ship at ``bearing`` relative to its bow."""
    course = own[2] + bearing
    return own[0] + distance * math.cos(course), own[1] + distance * math.sin(course)


def test_frame_is_84x84_rgb_uint8(renderer: Renderer) -> None:
    frame = renderer.draw(OWN, [], WAYPOINT)
    assert frame.shape == (84, 84, 3)
    assert frame.dtype == np.uint8
    assert frame.flags.writeable and frame.flags.c_contiguous


def test_only_config_colours_no_antialiasing(renderer: Renderer) -> None:
    """No blended pixels: every pixel is exactly one element's colour."""
    target = (*offset(OWN, 3 * NM, math.radians(40)), math.radians(250))
    frame = renderer.draw((OWN[0], OWN[1], math.radians(17)), [target], WAYPOINT)
    colours = {tuple(int(v) for v in p) for p in frame.reshape(-1, 3)}
    assert colours <= ALL_COLOURS


@pytest.mark.parametrize(
    "colour",
    [
        config.COLOUR_SEA,
        config.COLOUR_R,
        config.COLOUR_r,
        config.COLOUR_DOMAIN,
        config.COLOUR_BUMPER,
        config.COLOUR_OWN,
    ],
    ids=["sea", "R", "r", "domain", "own_bumper", "own_ship"],
)
def test_own_ship_elements_present_without_targets(renderer: Renderer, colour: tuple) -> None:
    assert mask(renderer.draw(OWN, [], WAYPOINT), colour).any()


def test_own_ship_at_centre(renderer: Renderer) -> None:
    # Waypoint dead astern, so the white line runs down and cannot be taken for the ship ahead.
    frame = renderer.draw(OWN, [], (-12 * NM, 0.0))
    assert tuple(frame[CENTRE, CENTRE]) == config.COLOUR_OWN
    own_ahead = mask(frame, config.COLOUR_OWN)[: CENTRE + 1]
    rows, cols = np.nonzero(own_ahead)
    # The hull ahead of the centre is a few pixels, centred on the middle column.
    assert rows.min() >= CENTRE - 4 and abs(cols.mean() - CENTRE) < 0.5


def test_circles_R_and_r_have_their_radii(renderer: Renderer) -> None:
    """Whole circle R in view (docs/guide/decisions.md#observation), both circles centred on the own
    ship at radius R and r."""
    frame = renderer.draw(OWN, [], WAYPOINT)
    for colour, radius in ((config.COLOUR_R, config.COLREG_R), (config.COLOUR_r, config.COLREG_r)):
        rows, cols = np.nonzero(mask(frame, colour))
        expected = radius * renderer.scale
        assert rows.min() > 0 and cols.min() > 0 and rows.max() < SIZE - 1 and cols.max() < SIZE - 1
        assert abs((rows.max() - rows.min()) / 2 - expected) <= 1.0
        assert abs((cols.max() - cols.min()) / 2 - expected) <= 1.0
        assert abs((rows.max() + rows.min()) / 2 - CENTRE) <= 0.5


def test_full_window_shows_whole_circle_R() -> None:
    renderer = Renderer(config.WINDOW_SIZE)
    frame = renderer.draw(OWN, [], WAYPOINT)
    rows, cols = np.nonzero(mask(frame, config.COLOUR_R))
    c, expected = config.WINDOW_SIZE // 2, config.COLREG_R * renderer.scale
    assert rows.min() > 0 and cols.min() > 0
    assert rows.max() < config.WINDOW_SIZE - 1 and cols.max() < config.WINDOW_SIZE - 1
    assert c - rows.min() >= expected - 1 and cols.max() - c >= expected - 1
    renderer.close()


def test_domain_is_vertical_ellipse(renderer: Renderer) -> None:
    """Half axes 4L along the heading (up the screen) and 1.6L across (§4.2.1)."""
    frame = renderer.draw(OWN, [], (-12 * NM, 0.0))
    rows, cols = np.nonzero(mask(frame, config.COLOUR_DOMAIN))
    assert rows.max() - rows.min() > cols.max() - cols.min()
    assert abs(centroid(mask(frame, config.COLOUR_DOMAIN))[1] - CENTRE) < 0.5


def test_waypoint_line_points_at_the_waypoint(renderer: Renderer) -> None:
    # Waypoint dead ahead: white pixels straight up, well clear of the own-ship polygon.
    white = mask(renderer.draw(OWN, [], WAYPOINT), config.COLOUR_WAYPOINT_LINE)
    far = white[: CENTRE - 8]
    assert far.any()
    assert np.all(np.nonzero(far)[1] == CENTRE)
    # Waypoint 3 nm on the starboard beam, inside the window: line and marker to the right.
    frame = renderer.draw(OWN, [], offset(OWN, 3 * NM, math.pi / 2))
    white = mask(frame, config.COLOUR_WAYPOINT_LINE)
    rows, cols = np.nonzero(white)
    assert cols.max() >= CENTRE + round(3 * NM * renderer.scale)
    assert not white[: CENTRE - 4].any()  # nothing drawn ahead of the bow


def test_waypoint_beyond_window_is_clipped(renderer: Renderer) -> None:
    frame = renderer.draw(OWN, [], (OWN[0] + 1e6, OWN[1] + 1e6))
    white = mask(frame, config.COLOUR_WAYPOINT_LINE)
    assert white[0].any() or white[:, -1].any()  # reaches the window's edge


@pytest.mark.parametrize("heading_deg", [0.0, 30.0, 45.0, 90.0, 135.0, 200.0, 271.0, 315.0])
def test_target_in_view_is_green_with_bumper(renderer: Renderer, heading_deg: float) -> None:
    """A target ship 3 nm on the starboard beam is drawn green with its bumper around it."""
    own = (OWN[0], OWN[1], math.radians(heading_deg))
    target = (*offset(own, 3 * NM, math.pi / 2), math.radians(heading_deg + 123.0))
    frame = renderer.draw(own, [target], WAYPOINT)
    green = mask(frame, config.COLOUR_TARGET)
    assert green.sum() >= 6  # at least the minimum 4 x 3 px hull, whatever its heading
    # Target bumper: bumper colour well right of the own ship's bumper (3 px either side).
    bumper = mask(frame, config.COLOUR_BUMPER)
    assert bumper[:, CENTRE + 6 :].any()


def test_target_bumper_extends_ahead_of_it(renderer: Renderer) -> None:
    """Most of the bumper is ahead of the ship (BUMPER_AHEAD_FRACTION), so it shows the heading."""
    target = (*offset(OWN, 3 * NM, math.pi / 2), math.pi / 2)  # abeam, heading away to the right
    frame = renderer.draw(OWN, [target], (-12 * NM, 0.0))
    bumper = mask(frame, config.COLOUR_BUMPER)
    bumper[:, : CENTRE + 6] = False  # drop the own ship's bumper
    ship_col = centroid(mask(frame, config.COLOUR_TARGET))[1]
    cols = np.nonzero(bumper)[1]
    assert cols.max() - ship_col > ship_col - cols.min()


def test_target_out_of_view_draws_nothing(renderer: Renderer) -> None:
    empty = renderer.draw(OWN, [], WAYPOINT)
    for far in ((0.0, 20 * NM), (-6 * NM + 7 * NM, 7 * NM), (1e7, -1e7)):
        frame = renderer.draw(OWN, [(*far, 1.0)], WAYPOINT)
        assert not mask(frame, config.COLOUR_TARGET).any()
        np.testing.assert_array_equal(frame, empty)


@pytest.mark.parametrize("heading_deg", [0.0, 37.0, 90.0, 180.0, 245.0, 315.0])
def test_rotation_ahead_is_up_starboard_is_right(renderer: Renderer, heading_deg: float) -> None:
    """Whatever the own heading, a target dead ahead is above the centre, one to starboard right."""
    own = (1234.0, -567.0, math.radians(heading_deg))
    ahead = (*offset(own, 2 * NM, 0.0), 0.3)
    row, col = centroid(mask(renderer.draw(own, [ahead], WAYPOINT), config.COLOUR_TARGET))
    expected = 2 * NM * renderer.scale
    assert abs(col - CENTRE) <= 1.0 and abs((CENTRE - row) - expected) <= 1.5

    starboard = (*offset(own, 2 * NM, math.pi / 2), 0.3)
    row, col = centroid(mask(renderer.draw(own, [starboard], WAYPOINT), config.COLOUR_TARGET))
    assert abs(row - CENTRE) <= 1.0 and abs((col - CENTRE) - expected) <= 1.5


def test_frame_changes_when_target_moves(renderer: Renderer) -> None:
    target = (-3 * NM, 3 * NM, math.radians(270))
    moved = (target[0], target[1] - 0.5 * NM, target[2])  # 0.5 nm further west
    before = renderer.draw(OWN, [target], WAYPOINT)
    after = renderer.draw(OWN, [moved], WAYPOINT)
    assert not np.array_equal(before, after)
    col_before = centroid(mask(before, config.COLOUR_TARGET))[1]
    assert centroid(mask(after, config.COLOUR_TARGET))[1] < col_before  # moved left on screen


def test_several_targets_each_drawn(renderer: Renderer) -> None:
    targets = [(*offset(OWN, 3 * NM, b), 0.0) for b in (math.radians(-60), math.radians(60))]
    green = mask(renderer.draw(OWN, targets, WAYPOINT), config.COLOUR_TARGET)
    assert green[:, :CENTRE].any() and green[:, CENTRE:].any()


def test_one_state_draws_one_frame_whatever_was_drawn_before() -> None:
    state = ((OWN[0], OWN[1], 0.4), [(-3 * NM, 3 * NM, 4.7), (-4 * NM, -1 * NM, 1.0)], WAYPOINT)
    first, second = Renderer(SIZE), Renderer(SIZE)
    a = first.draw(*state)
    first.draw(OWN, [(-5 * NM, 0.5 * NM, 2.0)], (0.0, 0.0))  # a different frame between
    np.testing.assert_array_equal(a, first.draw(*state))
    np.testing.assert_array_equal(a, second.draw(*state))
    first.close()
    np.testing.assert_array_equal(a, first.draw(*state))  # a fresh surface after close()


def test_returned_frames_are_independent(renderer: Renderer) -> None:
    """Each call returns its own array (the surface is reused, the frame must not alias it)."""
    a = renderer.draw(OWN, [(-3 * NM, 3 * NM, 4.7)], WAYPOINT)
    kept = a.copy()
    renderer.draw(OWN, [], WAYPOINT)
    np.testing.assert_array_equal(a, kept)
