"""distill.features: the student's image and prompt inputs, checked against vectors by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vlm_social_nav.distill.features import (
    MOTIONS,
    SECTORS,
    StudentInputConfig,
    image_input,
    prompt_feature_names,
    prompt_input,
    prompt_size,
    robot_frame_tracks,
)
from vlm_social_nav.social.prompt import build_prompt
from vlm_social_nav.types import RobotState, TrackedPerson

# A small config, so that the expected vectors can be written slot by slot.
SMALL = StudentInputConfig(
    people=2, speed_slots=4, speed_step=0.1, people_range=8.0, max_count=6, tracks=0
)
# The same with two track slots (the tracks' layout, after the words').
TRACKED = SMALL.model_copy(update={"tracks": 2, "speed_scale": 1.5, "approach_horizon": 10.0})


def slot(name: str, config: StudentInputConfig = SMALL) -> int:
    return prompt_feature_names(config).index(name)


def test_image_input_is_exact_block_means_in_chw_order():
    """A 4x4 frame -> a 2x2 input: each value is the mean of its 2x2 block / 255, channels first."""
    image = np.zeros((4, 4, 3), np.uint8)
    image[:2, :2, 0] = 255  # red: top-left block full -> 1.0
    image[0, 2, 1] = 255  # green: one pixel of the top-right block -> 255 / (4 * 255) = 0.25
    image[2:, :, 2] = [[10, 20, 30, 40], [50, 60, 70, 80]]  # blue, bottom blocks
    got = image_input(image, StudentInputConfig(image_width=2, image_height=2))
    # bottom-left blue: (10 + 20 + 50 + 60) / 4 = 35; bottom-right: (30 + 40 + 70 + 80) / 4 = 55
    want = np.zeros((3, 2, 2), np.float32)
    want[0, 0, 0] = 1.0
    want[1, 0, 1] = 0.25
    want[2, 1] = [35 / 255, 55 / 255]
    assert got.dtype == np.float32 and got.shape == (3, 2, 2)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-7)  # float32 rounding of a mean


def test_image_input_of_a_size_that_does_not_divide_the_frame():
    """20 rows -> 8: the block edges are floor(i * 20 / 8) = 0, 2, 5, 7, 10, ... so blocks of 2
    and 3 rows alternate; the 8 columns -> 8 are the columns themselves."""
    image = np.zeros((20, 8, 3), np.uint8)
    image[:, :, 0] = (10 * np.arange(20))[:, None]  # red = 10 * row
    got = image_input(image, StudentInputConfig(image_width=8, image_height=8))
    # rows 0-1: (0 + 10) / 2 = 5; rows 2-4: (20 + 30 + 40) / 3 = 30; rows 5-6: 55;
    # rows 7-9: (70 + 80 + 90) / 3 = 80
    np.testing.assert_allclose(got[0, :4, 3], np.array([5, 30, 55, 80]) / 255, atol=1e-7)
    assert not got[1:].any()


def test_image_input_of_a_frame_of_the_input_size_is_the_frame_itself():
    """No shrinking: each value is its own pixel / 255 (a frame exactly as large is fine)."""
    image = np.random.default_rng(2).integers(0, 256, (60, 80, 3), dtype=np.uint8)
    got = image_input(image, StudentInputConfig())
    np.testing.assert_allclose(got, image.transpose(2, 0, 1) / 255, rtol=0, atol=1e-7)


def test_image_input_of_the_camera_frame_to_the_default_size():
    """320x240 -> 80x60 (the default): the mean of each 4x4 block."""
    rng = np.random.default_rng(0)
    image = rng.integers(0, 256, (240, 320, 3), dtype=np.uint8)
    got = image_input(image, StudentInputConfig())
    assert got.shape == (3, 60, 80)
    # brute force: the block at row 7, column 11 by a plain sum
    block = image[28:32, 44:48, :].astype(np.float64)
    np.testing.assert_allclose(got[:, 7, 11], block.sum(axis=(0, 1)) / 16 / 255, atol=1e-7)


@pytest.mark.parametrize(
    "image",
    [
        np.zeros((60, 80), np.uint8),  # grey
        np.zeros((60, 80, 4), np.uint8),  # RGBA
        np.zeros((60, 80, 3), np.float32),  # not uint8
        np.zeros((59, 80, 3), np.uint8),  # smaller than the input
    ],
)
def test_image_input_rejects_what_is_not_a_large_enough_rgb_frame(image):
    """One-line ValueErrors, no silent resampling of something else."""
    with pytest.raises(ValueError, match="student image") as info:
        image_input(image, StudentInputConfig())
    assert "\n" not in str(info.value)


def test_prompt_size_matches_the_names():
    """Every slot is named; the layout of the module docstring: 1 + S + 3 + 2 + people * 17
    + the 5 x 8 motion grid."""
    assert prompt_size(SMALL) == len(prompt_feature_names(SMALL))
    per_person = 4 + len(SECTORS) + len(MOTIONS)  # 4 + 8 + 5 = 17
    assert prompt_size(SMALL) == 1 + 4 + 3 + 2 + 2 * per_person + 5 * 8 == 84
    no_grid = SMALL.model_copy(update={"motion_grid": False})
    assert prompt_size(no_grid) == len(prompt_feature_names(no_grid)) == 44


def test_prompt_input_of_a_prompt_with_people_by_hand():
    """The whole vector of a prompt with a people section, slot by slot."""
    prompt = build_prompt(
        0.28,
        0.3,  # > heading_threshold 0.05: "left"
        people=[
            "- 3 people",
            "- 1.8 m ahead, slightly left, walking toward you",
            "- 4.0 m to your right, standing",
            "- 6.5 m behind you, crossing from your left to your right",
        ],
    )
    want = np.zeros(prompt_size(SMALL), np.float32)
    want[slot("v")] = 0.28
    want[slot("v>=0.1")] = want[slot("v>=0.2")] = 1.0  # 0.28 >= 0.1, 0.2; < 0.3, 0.4
    want[slot("heading=left")] = 1.0
    want[slot("people_section")] = 1.0
    want[slot("people_count")] = 3 / 6
    # nearest: 1.8 m at the sector's middle bearing +37.5 deg
    want[slot("p0.present")] = 1.0
    want[slot("p0.distance")] = 1.8 / 8
    want[slot("p0.x")] = 1.8 * math.cos(math.radians(37.5)) / 8
    want[slot("p0.y")] = 1.8 * math.sin(math.radians(37.5)) / 8
    want[slot("p0.sector=ahead, slightly left")] = 1.0
    want[slot("p0.motion=walking toward you")] = 1.0
    # second: 4.0 m at -90 deg: x = 0, y = -4 / 8
    want[slot("p1.present")] = 1.0
    want[slot("p1.distance")] = 4.0 / 8
    want[slot("p1.x")] = 0.0
    want[slot("p1.y")] = -0.5
    want[slot("p1.sector=to your right")] = 1.0
    want[slot("p1.motion=standing")] = 1.0
    # the third person is beyond `people` = 2: not in a person slot, but in the grid
    want[slot("grid.walking toward you.ahead, slightly left")] = 1 - 1.8 / 8  # 0.775
    want[slot("grid.standing.to your right")] = 1 - 4.0 / 8
    want[slot("grid.crossing from your left to your right.behind you")] = 1 - 6.5 / 8
    got = prompt_input(prompt, SMALL)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-7)  # float32 of cos / sin


def test_prompt_input_without_a_people_section():
    """The paper's prompt (`vsn ask`): ego speed and heading only, section flag 0."""
    prompt = build_prompt(0.0, -0.2)  # people None: no section; heading "right"
    want = np.zeros(prompt_size(SMALL), np.float32)
    want[slot("heading=right")] = 1.0
    np.testing.assert_array_equal(prompt_input(prompt, SMALL), want)


def test_prompt_input_with_no_people_tracked():
    """ "- no people tracked": section flag 1, count 0, no person slots."""
    prompt = build_prompt(0.45, 0.0, people=["- no people tracked"])
    want = np.zeros(prompt_size(SMALL), np.float32)
    want[slot("v")] = 0.45
    for k in (0.1, 0.2, 0.3, 0.4):  # 0.45 >= each
        want[slot(f"v>={k:g}")] = 1.0
    want[slot("heading=straight")] = 1.0
    want[slot("people_section")] = 1.0
    np.testing.assert_array_equal(prompt_input(prompt, SMALL), want)


def test_prompt_speed_thermometer_reaches_a_slot_at_its_exact_value():
    """0.20 (as the prompt prints it) reaches the 0.2 slot although 2 * 0.1 is 0.2000000004."""
    got = prompt_input(build_prompt(0.2, 0.0), SMALL)
    assert got[slot("v>=0.2")] == 1.0 and got[slot("v>=0.3")] == 0.0
    # the margin is 1e-6 and inclusive: 0.099999 (6 decimals) still reaches the 0.1 slot
    got = prompt_input("- linear velocity: 0.099999", SMALL)
    assert got[slot("v>=0.1")] == 1.0
    assert not prompt_input("- linear velocity: 0.099998", SMALL)[slot("v>=0.1")]


def test_prompt_input_clips_the_speed_and_counts():
    """v above speed_max is speed_max; a count above max_count is 1."""
    people = ["- 9 people"] + ["- 2.0 m ahead, standing"] * 9
    got = prompt_input(build_prompt(3.0, 0.0, people=people), SMALL)
    assert got[slot("v")] == pytest.approx(1.5)  # speed_max default 1.5 m/s
    assert got[slot("people_count")] == 1.0


def test_motion_grid_keeps_the_nearest_and_clips_far_people():
    """Two standing people ahead (5.0 m, then 2.0 m: not sorted): the nearer's closeness
    1 - 2 / 8 = 0.75; a person beyond people_range (9.6 m) gives 0, not a negative value."""
    people = ["- 3 people", "- 5.0 m ahead, standing", "- 2.0 m ahead, standing"]
    people.append("- 9.6 m to your left, walking toward you")
    got = prompt_input(build_prompt(0.3, 0.0, people=people), SMALL)
    assert got[slot("grid.standing.ahead")] == 0.75
    assert got[slot("grid.walking toward you.to your left")] == 0.0
    grid = [i for i, n in enumerate(prompt_feature_names(SMALL)) if n.startswith("grid.")]
    assert np.count_nonzero(got[grid]) == 1


def test_prompt_input_skips_lines_it_cannot_read():
    """A garbled person line is skipped; the next readable one takes the first slot; a free
    text without any section gives zeros there, not an error."""
    prompt = "\n".join(
        [
            "Ego state:",
            "- heading direction: sideways",  # not a heading word: no heading slot
            "- linear velocity: fast",  # not a number: v = 0
            "",
            "People around you:",
            "- 2 people",
            "- somebody somewhere",
            "- 3.0 m ahead, walking away from you",
            "",
            "- 1.0 m ahead, standing",  # after the section: not read
        ]
    )
    got = prompt_input(prompt, SMALL)
    want = np.zeros(prompt_size(SMALL), np.float32)
    want[slot("people_section")] = 1.0
    want[slot("people_count")] = 2 / 6
    want[slot("p0.present")] = 1.0
    want[slot("p0.distance")] = want[slot("p0.x")] = 3.0 / 8
    want[slot("p0.sector=ahead")] = 1.0
    want[slot("p0.motion=walking away from you")] = 1.0
    want[slot("grid.walking away from you.ahead")] = 1 - 3.0 / 8
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-7)
    assert not prompt_input("hello", SMALL).any()


def test_prompt_words_are_the_ones_social_prompt_writes():
    """Every sector and motion word of social.prompt lands in its one-hot slot."""
    from vlm_social_nav.social.prompt import bearing_words, motion_words

    for bearing in range(-179, 181, 7):
        x, y = math.cos(math.radians(bearing)), math.sin(math.radians(bearing))
        where = bearing_words(x, y)
        got = prompt_input(
            build_prompt(0.3, 0, people=["- 1 person", f"- 2.0 m {where}, standing"]), SMALL
        )
        assert got[slot(f"p0.sector={where}")] == 1.0, where
    for vx, vy in [(0, 0), (-1, 0), (1, 0), (0, 1), (0, -1)]:
        how = motion_words(2.0, 0.0, vx, vy, 0.2)
        got = prompt_input(
            build_prompt(0.3, 0, people=["- 1 person", f"- 2.0 m ahead, {how}"]), SMALL
        )
        assert got[slot(f"p0.motion={how}")] == 1.0, how


def test_track_slots_by_hand():
    """Two tracks at robot speed 0.5 m/s, the farther listed first (slots go nearest first).

    Near: (2, 0), standing. Relative motion r = (0 - 0.5, 0) = (-0.5, 0): closing at
    -(2 * -0.5) / 2 = 0.5 m/s (/ 1.5), closest at t = -(2 * -0.5) / 0.25 = 4 s (/ 10), at
    (2 - 0.5 * 4, 0) = (0, 0): distance 0, y 0.
    Far: (0, -3) walking 1 m/s to the robot's left (vy = 1): r = (-0.5, 1), |r|^2 = 1.25,
    p . r = -3: closing 3 / 3 = 1 m/s, t = 3 / 1.25 = 2.4 s, at (-1.2, -0.6): distance
    sqrt(1.8), y -0.6."""
    tracks = np.array([[0.0, -3.0, 0.0, 1.0, 0.25], [2.0, 0.0, 0.0, 0.0, 0.3]])
    prompt = build_prompt(0.5, 0.0)
    got = prompt_input(prompt, TRACKED, tracks)
    words = prompt_input(prompt, SMALL)
    np.testing.assert_array_equal(got[: len(words)], words)  # the words' slots unchanged
    want = {
        "t0.present": 1, "t0.x": 2 / 8, "t0.y": 0, "t0.vx": 0, "t0.vy": 0, "t0.distance": 2 / 8,
        "t0.cos": 1, "t0.sin": 0, "t0.closing": 0.5 / 1.5, "t0.t_closest": 0.4,
        "t0.closest": 0, "t0.closest_y": 0,
        "t1.present": 1, "t1.x": 0, "t1.y": -3 / 8, "t1.vx": 0, "t1.vy": 1 / 1.5,
        "t1.distance": 3 / 8, "t1.cos": 0, "t1.sin": -1, "t1.closing": 1 / 1.5,
        "t1.t_closest": 0.24, "t1.closest": math.sqrt(1.8) / 8, "t1.closest_y": -0.6 / 8,
    }  # fmt: skip
    assert len(got) == prompt_size(TRACKED) == len(words) + 2 * 12
    for name, value in want.items():
        assert got[slot(name, TRACKED)] == pytest.approx(value, abs=1e-7), name


def test_track_slots_pad_clip_and_keep_the_nearest():
    """Fewer tracks than slots: zeros after; more: the nearest `tracks` of them. A track moving
    with the robot (no relative motion) closes at 0, t 0, closest where it is; one far away
    moving away is clipped to the horizon and to a distance of 1."""
    prompt = build_prompt(1.0, 0.0)
    names = prompt_feature_names(TRACKED)
    one = prompt_input(prompt, TRACKED, np.array([[3.0, 1.0, 1.0, 0.0, 0.25]]))
    assert one[slot("t0.present", TRACKED)] == 1
    assert one[slot("t0.closing", TRACKED)] == 0 and one[slot("t0.t_closest", TRACKED)] == 0
    assert one[slot("t0.closest", TRACKED)] == pytest.approx(math.sqrt(10) / 8)
    assert one[slot("t0.closest_y", TRACKED)] == pytest.approx(1 / 8)
    assert not np.any(one[[i for i, n in enumerate(names) if n.startswith("t1.")]])
    three = np.array([[9.0, 0.0, 0.0, 0.0, 0.25], [-1.0, 0.0, 0.0, 0.0, 0.25],
                      [0.0, 2.0, 0.0, 0.0, 0.25]])  # fmt: skip
    got = prompt_input(prompt, TRACKED, three)
    assert got[slot("t0.x", TRACKED)] == pytest.approx(-1 / 8)  # nearest: 1 m behind
    assert got[slot("t1.y", TRACKED)] == pytest.approx(2 / 8)  # then 2 m to the left
    away = prompt_input(build_prompt(0.0, 0.0), TRACKED, np.array([[30.0, 0.0, 2.0, 0.0, 0.2]]))
    assert away[slot("t0.t_closest", TRACKED)] == 0  # moving away: closest now
    assert away[slot("t0.closest", TRACKED)] == 1  # 30 / 8 clipped to 1
    assert away[slot("t0.closing", TRACKED)] == pytest.approx(-2 / 1.5)
    behind = prompt_input(build_prompt(0.0, 0.0), TRACKED, np.array([[-30.0, 0.0, 0.1, 0.0, 0.2]]))
    assert behind[slot("t0.t_closest", TRACKED)] == 1  # 300 s, clipped to the 10 s horizon
    for tracks in (None, np.zeros((0, 5))):
        np.testing.assert_array_equal(
            prompt_input(prompt, TRACKED, tracks)[len(prompt_input(prompt, SMALL)) :], 0
        )


def test_robot_frame_tracks_turns_world_tracks_into_the_robot_frame():
    """A robot at (1, 1) facing +y (theta = pi / 2): a person at (1, 3) walking +y is 2 m
    ahead walking away (vx = 1); one at (0, 1) walking +x is 1 m to the left, walking to the
    robot's right (vy = -1)."""
    state = RobotState(1.0, 1.0, math.pi / 2, 0.4, 0.0)
    people = (
        TrackedPerson(id=1, x=1.0, y=3.0, vx=0.0, vy=1.0, radius=0.3),
        TrackedPerson(id=2, x=0.0, y=1.0, vx=1.0, vy=0.0),
    )
    got = robot_frame_tracks(people, state)
    want = [[2.0, 0.0, 1.0, 0.0, 0.3], [0.0, 1.0, 0.0, -1.0, 0.25]]
    np.testing.assert_allclose(got, want, atol=1e-12)
    assert robot_frame_tracks(None, state).shape == (0, 5)
    assert robot_frame_tracks(people, None).shape == (0, 5)
    assert robot_frame_tracks((), state).shape == (0, 5)


def test_track_slots_at_the_robot_fast_and_far_sideways():
    """A track exactly at the robot (d = 0): bearing (1, 0), closing 0. One at (0.6, 0.8)
    (d = 1, not beyond): its bearing is (0.6, 0.8). Velocities are divided by speed_scale
    (vx 3 -> 2) and every slot is clipped to [-10, 10] (vx 30 m/s -> 10, -30 -> -10); the
    closest approach's y / R to [-1, 1] (standing 20 m to either side, the robot at rest:
    closest now, at y = -20 and +20)."""
    rest = build_prompt(0.0, 0.0)
    at_robot = prompt_input(rest, TRACKED, np.array([[0.0, 0.0, 0.5, 0.0, 0.25]]))
    assert at_robot[slot("t0.cos", TRACKED)] == 1 and at_robot[slot("t0.sin", TRACKED)] == 0
    assert at_robot[slot("t0.closing", TRACKED)] == 0
    near = prompt_input(rest, TRACKED, np.array([[0.6, 0.8, 3.0, -1.5, 0.25]]))
    assert near[slot("t0.cos", TRACKED)] == pytest.approx(0.6)
    assert near[slot("t0.sin", TRACKED)] == pytest.approx(0.8)
    assert near[slot("t0.vx", TRACKED)] == pytest.approx(2.0)
    assert near[slot("t0.vy", TRACKED)] == pytest.approx(-1.0)
    # p . r = 0.6 * 3 + 0.8 * -1.5 = 0.6 at rest: closing at -0.6 / 1 / 1.5 (moving away)
    assert near[slot("t0.closing", TRACKED)] == pytest.approx(-0.4)
    fast = np.array([[2.0, 0.0, 30.0, -30.0, 0.25]])
    got = prompt_input(rest, TRACKED, fast)
    assert (got[slot("t0.vx", TRACKED)], got[slot("t0.vy", TRACKED)]) == (10.0, -10.0)
    side = np.array([[0.0, -20.0, 0.0, 0.0, 0.25], [0.0, 20.5, 0.0, 0.0, 0.25]])
    got = prompt_input(rest, TRACKED, side)
    assert got[slot("t0.closest_y", TRACKED)] == -1  # -20 / 8 clipped
    assert got[slot("t1.closest_y", TRACKED)] == 1  # 20.5 / 8 clipped


def test_a_person_line_with_an_unknown_word_stays_out_of_the_grid():
    """A sector the student knows with a motion word it does not (or the other way round):
    the person fills its slot where it can, and the order-free grid not at all."""
    prompt = build_prompt(0.3, 0.0, people=["- 2 people", "- 2.0 m ahead, dancing",
                                            "- 3.0 m over there, standing"])  # fmt: skip
    got = prompt_input(prompt, SMALL)
    names = prompt_feature_names(SMALL)
    assert not any(got[i] for i, n in enumerate(names) if n.startswith("grid."))
    assert got[slot("p0.sector=ahead")] == 1 and got[slot("p1.motion=standing")] == 1


def test_robot_frame_tracks_at_a_general_heading():
    """theta = atan2(3, 4) (cos 0.8, sin 0.6): a person at the robot's (1, 1) + 5 (0.8, 0.6)
    walking (0.8, 0.6) is 5 m ahead walking away at 1 m/s; walking (-0.6, 0.8), 5 m ahead
    crossing to the left at 1 m/s."""
    theta = math.atan2(3.0, 4.0)
    state = RobotState(1.0, 1.0, theta, 0.0, 0.0)
    people = (
        TrackedPerson(id=1, x=5.0, y=4.0, vx=0.8, vy=0.6),
        TrackedPerson(id=2, x=5.0, y=4.0, vx=-0.6, vy=0.8, radius=0.4),
    )
    got = robot_frame_tracks(people, state)
    want = [[5.0, 0.0, 1.0, 0.0, 0.25], [5.0, 0.0, 0.0, 1.0, 0.4]]
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_tracks_at_equal_distances_keep_their_order():
    """Ties in distance keep the tracks' own order (a stable sort): 17 tracks ahead at 1, 2 or
    3 m, each with its index as vx; the four slots get the 1 m tracks 3, 4, 5, 6 in order
    (numpy's default sort gives 3, 6, 5, 4 here)."""
    distances = [3, 2, 2, 1, 1, 1, 1, 1, 1, 3, 2, 3, 2, 2, 3, 3, 2]
    tracks = np.array([[d, 0.0, float(i), 0.0, 0.25] for i, d in enumerate(distances)])
    four = TRACKED.model_copy(update={"tracks": 4, "speed_scale": 1.0})
    got = prompt_input(build_prompt(0.0, 0.0), four, tracks)
    assert [got[slot(f"t{k}.vx", four)] for k in range(4)] == [3.0, 4.0, 5.0, 6.0]


def test_a_relative_speed_at_the_threshold_counts_as_none():
    """|r|^2 = 1e-12 exactly (vx = -1e-6 at rest: 1e-6 ** 2 == 1e-12 in floats) is not above
    the 1e-12 threshold: closest now (t 0), not 2e6 s later clipped to the horizon."""
    assert (1e-6) ** 2 == 1e-12
    got = prompt_input(build_prompt(0.0, 0.0), TRACKED, np.array([[2.0, 0.0, -1e-6, 0.0, 0.25]]))
    assert got[slot("t0.t_closest", TRACKED)] == 0
    assert got[slot("t0.closest", TRACKED)] == pytest.approx(2 / 8)
