"""The synthetic VLM: φ_s signs from box layouts, sub-goal advance, φ_C, φ_D, labels, factory."""

from __future__ import annotations

import numpy as np
import pytest
from vlm_helpers import ROBODESK_SPACE

from vlmpc.types import GOAL_STEP, Box, Observation, Privileged, Task
from vlmpc.vlm import make_vlm
from vlmpc.vlm.base import Localization
from vlmpc.vlm.factory import reads_boxes
from vlmpc.vlm.synthetic import SyntheticVLM, describe_synthetic
from vlmpc.vlm.synthetic_errors import ErrorRates
from vlmpc.vlm.synthetic_sight import SightError, Stage, TaskSight, WorldSight, load_sight

SPACE = ROBODESK_SPACE
IMAGE = np.zeros((64, 64, 3), dtype=np.uint8)


def _read(task: str, instruction: str | None) -> TaskSight:
    if task == "press":
        return TaskSight((Stage("cup", "press the cup", height="down_when_over", grip="closed"),))
    if task == "carry":
        return TaskSight(
            (
                Stage("cup", "reach the cup", advance="reached"),
                Stage("cup", "hold the cup", grip="closed", advance="inside"),
                Stage("plate", "over the plate", grip="closed", advance="reached", fixed=True),
            ),
            interference=("cup2",),
            multi_stage=True,
        )
    raise SightError(f"unknown task {task}")


# dx moves the effector right in the image, dy up (away from the camera), dz is the height
SIGHT = WorldSight(
    world="flat",
    axes={"dx": (4.0, 0.0), "dy": (0.0, -5.0)},
    reference_size=64,
    read=_read,
    view_axis="dy",
    height_axis="dz",
    entities=("end_effector", "cup", "cup2", "plate"),
    similar=(("cup", "cup2"),),
)


def _box(cx: float, cy: float, half: float = 3.0) -> Box:
    return Box(cx - half, cy - half, cx + half, cy + half)


def _obs(step: int, boxes: dict[str, Box], **extra: object) -> Observation:
    return Observation(
        image=IMAGE, step=step, privileged=Privileged(world="flat", boxes=dict(boxes), extra=extra)
    )


def _vlm(rates: ErrorRates | str = "perfect", frames: int = 2) -> SyntheticVLM:
    return SyntheticVLM("flat", rates, sight=SIGHT, advance_frames=frames)


PRESS = Task("press", instruction="press the cup")
CARRY = Task("carry", instruction="put the cup on the plate")


@pytest.mark.parametrize(
    ("cup", "want"),
    [
        ((50.0, 32.0), {"dx": 1, "dy": 0}),  # right of the hand
        ((10.0, 32.0), {"dx": -1, "dy": 0}),  # left
        ((32.0, 10.0), {"dx": 0, "dy": 1}),  # up the image: away from the camera
        ((32.0, 55.0), {"dx": 0, "dy": -1}),  # down the image: toward the camera
        ((52.0, 54.0), {"dx": 1, "dy": -1}),
        ((33.0, 31.0), {"dx": 0, "dy": 0}),  # inside the dead zone
        ((35.5, 32.0), {"dx": 0, "dy": 0}),  # 1-2 dead zones off: over enough to press
    ],
)
def test_direction_signs_follow_the_image_layout(
    cup: tuple[float, float], want: dict[str, int]
) -> None:
    obs = _obs(1, {"end_effector": _box(32, 32), "cup": _box(*cup)})
    reply = _vlm().propose_direction(obs, PRESS, SPACE)
    assert {k: reply.signs[k] for k in ("dx", "dy")} == want
    assert reply.signs["dz"] == (-1 if want == {"dx": 0, "dy": 0} else 0)  # press once over it
    assert reply.signs["wrist"] == 0
    assert reply.gripper == 1 and reply.target == "cup"
    assert not reply.privileged and not reply.done


def test_nothing_seen_means_no_move() -> None:
    reply = _vlm().propose_direction(_obs(1, {"end_effector": _box(32, 32)}), PRESS, SPACE)
    assert set(reply.signs.values()) == {0}


def test_real_worlds_map_axes_through_their_cameras() -> None:
    robodesk, ur5, board = (load_sight(w) for w in ("robodesk", "ur5_table", "board"))
    # RoboDesk: dx right, dy up the image (the tracker's fitted Jacobian)
    assert robodesk.axes["dx"][0] > 0 and robodesk.axes["dy"][1] < 0
    assert robodesk.view_axis == "dy" and robodesk.height_axis == "dz"
    # UR5 front camera: dy right, dx (toward the camera) down the image
    assert ur5.axes["dy"][0] > 0 and abs(ur5.axes["dy"][1]) < 1e-9
    assert ur5.axes["dx"][1] > 0 and abs(ur5.axes["dx"][0]) < 1e-9
    assert ur5.view_axis == "dx"
    # board, top-down: dx down the image, dy right, nothing along the view
    assert board.axes["dx"][1] > 0 and board.axes["dy"][0] > 0 and board.view_axis is None


def test_the_sub_goal_advances_when_the_image_shows_it_for_k_frames() -> None:
    vlm = _vlm(frames=2)
    far = {"end_effector": _box(10, 10), "cup": _box(40, 40), "plate": _box(55, 10)}
    at_cup = {"end_effector": _box(40, 40, 5), "cup": _box(40, 40), "plate": _box(55, 10)}
    assert vlm.propose_direction(_obs(1, far), CARRY, SPACE).gripper == 0
    vlm.propose_direction(_obs(2, at_cup), CARRY, SPACE)  # 1 frame at the cup: not yet
    assert vlm._episode is not None and vlm._episode.stage == 0
    vlm.propose_direction(_obs(3, at_cup), CARRY, SPACE)  # 2 frames: reached
    assert vlm._episode.stage == 1
    # the cup is inside the hand's box now; two frames later the VLM heads for the plate
    for step in (4, 5):
        reply = vlm.propose_direction(_obs(step, at_cup), CARRY, SPACE)
    assert vlm._episode.stage == 2 and reply.target == "plate" and reply.gripper == 1
    assert reply.signs["dx"] == 1 and reply.signs["dy"] == 1  # the plate: right and up
    loc = vlm.localize(_obs(5, at_cup), CARRY)
    assert loc.subgoal_name == "plate" and loc.subgoal_fixed and not loc.privileged
    at_plate = {"end_effector": _box(55, 10, 5), "cup": _box(55, 10), "plate": _box(55, 10)}
    for step in (6, 7):
        reply = vlm.propose_direction(_obs(step, at_plate), CARRY, SPACE)
    assert reply.done


def test_one_frame_that_shows_it_is_not_enough() -> None:
    vlm = _vlm(frames=2)
    far = {"end_effector": _box(10, 10), "cup": _box(40, 40)}
    at_cup = {"end_effector": _box(40, 40, 5), "cup": _box(40, 40)}
    for step, boxes in enumerate((at_cup, far, at_cup, far), start=1):
        vlm.propose_direction(_obs(step, boxes), CARRY, SPACE)
    assert vlm._episode is not None and vlm._episode.stage == 0


def test_memory_resets_with_a_new_episode_or_task() -> None:
    vlm = _vlm(frames=1)
    at_cup = {"end_effector": _box(40, 40, 5), "cup": _box(40, 40)}
    vlm.propose_direction(_obs(3, at_cup), CARRY, SPACE)
    assert vlm._episode is not None and vlm._episode.stage == 1
    vlm.propose_direction(_obs(1, at_cup), CARRY, SPACE)  # the step went back: a new episode
    assert vlm._episode.stage == 1  # the new episode's first frame already shows the cup reached
    vlm.propose_direction(_obs(2, at_cup), PRESS, SPACE)  # another task
    assert vlm._episode.key[0] == "press" and vlm._episode.stage == 0
    vlm.reset()
    assert vlm._episode is None


def test_a_hidden_entity_under_the_hand_is_remembered_but_a_missing_one_is_not() -> None:
    vlm = _vlm()
    vlm.localize(_obs(1, {"end_effector": _box(10, 10), "cup": _box(40, 40)}), PRESS)
    under = vlm.localize(_obs(2, {"end_effector": _box(40, 40, 6)}), PRESS)
    assert under.subgoal == _box(40, 40)  # covered by the hand: still there
    away = vlm.localize(_obs(3, {"end_effector": _box(5, 5)}), PRESS)
    assert away.subgoal is None


def test_localize_boxes_what_the_task_names_and_only_what_is_visible() -> None:
    boxes = {"end_effector": _box(10, 10), "cup": _box(40, 40), "cup2": _box(20, 50)}
    loc = _vlm().localize(_obs(1, boxes, subgoal_next=np.ones(3)), CARRY)
    assert loc.end_effector == boxes["end_effector"] and loc.subgoal == boxes["cup"]
    assert loc.interference == (boxes["cup2"],) and loc.interference_names == ("cup2",)
    assert not loc.subgoal_fixed and not loc.privileged
    loc = _vlm().localize(_obs(1, {"end_effector": _box(10, 10)}), CARRY)
    assert loc.subgoal is None and loc.interference == ()


def test_confusion_returns_the_lookalike() -> None:
    boxes = {"end_effector": _box(10, 10), "cup": _box(40, 40), "cup2": _box(20, 50)}
    vlm = _vlm(ErrorRates(confusion_rate=1.0))
    assert vlm.localize(_obs(1, boxes), PRESS).subgoal == boxes["cup2"]


def test_weight_follows_the_instruction_and_the_goal_kind() -> None:
    goal = np.zeros((64, 64, 3), dtype=np.uint8)
    obs = _obs(1, {})
    assert _vlm().choose_weight(obs, PRESS).w_pixel == 0.0  # no goal image
    assert _vlm().choose_weight(obs, Task("press", "press the cup", goal)).w_pixel == 1.0
    reply = _vlm().choose_weight(obs, Task("carry", "put the cup on the plate", goal))
    assert reply.w_pixel == 0.5 and not reply.privileged


def test_same_seed_same_answers_other_seed_other_answers() -> None:
    boxes = {"end_effector": _box(20, 20), "cup": _box(40, 40), "cup2": _box(20, 50)}

    def answers(seed: int) -> list[object]:
        vlm = SyntheticVLM("flat", "gpt4ox3", seed=seed, sight=SIGHT)
        out: list[object] = []
        for step in range(1, 30):
            out += [vlm.propose_direction(_obs(step, boxes), PRESS, SPACE)]
            out += [vlm.localize(_obs(step, boxes), PRESS)]
        return out

    assert answers(1) == answers(1)
    assert answers(1) != answers(2)


def test_description_and_labels_name_the_preset_and_its_rates() -> None:
    vlm = _vlm("qwen25vl")
    d = vlm.describe()
    assert d["vlm"] == "synthetic:qwen25vl" and d["privileged"] is False
    assert d["rates"]["miss_rate"] == 0.05 and "arXiv:2502.13923" in d["rates"]["source"]
    text = describe_synthetic("synthetic:gpt4o")
    assert "not privileged" in text and "sign_flip 0.1" in text


def test_factory_builds_the_synthetic_vlm_for_each_world() -> None:
    for world in ("robodesk", "board", "ur5_table"):
        vlm = make_vlm("synthetic:gpt4o?seed=3", world=world)
        assert isinstance(vlm, SyntheticVLM) and vlm.seed == 3 and vlm.spec == "synthetic:gpt4o"
    assert reads_boxes("synthetic:perfect") and reads_boxes("oracle")
    assert not reads_boxes("openai:gpt-4o")
    with pytest.raises(ValueError, match="presets: perfect"):
        make_vlm("synthetic:gpt5", world="robodesk")
    with pytest.raises(ValueError, match="seed must be an integer"):
        make_vlm("synthetic:perfect?seed=x", world="robodesk")
    with pytest.raises(ValueError, match="options: seed"):
        make_vlm("synthetic:perfect?temperature=1", world="robodesk")
    with pytest.raises(SightError, match="no sight table for world 'toy'"):
        make_vlm("synthetic:perfect", world="toy")


def test_a_spec_may_set_single_rates_and_its_label_says_so() -> None:
    vlm = make_vlm("synthetic:gpt4o?center_jitter=0&scale_error=0&seed=2", world="robodesk")
    assert isinstance(vlm, SyntheticVLM) and vlm.seed == 2
    assert vlm.rates.center_jitter == vlm.rates.scale_error == 0.0
    assert vlm.rates.sign_flip == 0.1  # the rest is gpt4o's
    assert vlm.spec == "synthetic:gpt4o?center_jitter=0&scale_error=0"
    text = describe_synthetic(vlm.spec)
    assert "center_jitter 0," in text and "set by the spec" in text
    with pytest.raises(ValueError, match="miss_rate must be a probability"):
        make_vlm("synthetic:gpt4o?miss_rate=1.5", world="robodesk")
    with pytest.raises(ValueError, match="sign_flip must be a number"):
        make_vlm("synthetic:gpt4o?sign_flip=often", world="robodesk")


def test_unknown_task_is_a_configuration_error() -> None:
    with pytest.raises(SightError, match="unknown task"):
        _vlm().propose_direction(_obs(1, {}), Task("juggle", instruction="juggle"), SPACE)


def test_a_sub_goal_out_of_sight_is_searched_for_the_worlds_way() -> None:
    from dataclasses import replace

    vlm = SyntheticVLM("flat", "perfect", sight=replace(SIGHT, search={"dz": 1, "dy": -1}))
    reply = vlm.propose_direction(_obs(1, {"end_effector": _box(32, 32)}), PRESS, SPACE)
    assert reply.signs == {"dx": 0, "dy": -1, "dz": 1, "wrist": 0}
    seen = {"end_effector": _box(32, 32), "cup": _box(50, 32)}
    assert vlm.propose_direction(_obs(2, seen), PRESS, SPACE).signs["dz"] == 0  # found: no search


def test_phi_c_on_the_goal_image_answers_from_it_and_leaves_the_episode_alone() -> None:
    """The goal view (step GOAL_STEP) is perceived on its own: its boxes, the current stage's
    entity, the same reply at every step, and the episode's answers as if it were never asked."""
    boxes = {"end_effector": _box(20, 20), "cup": _box(40, 40), "cup2": _box(20, 50)}
    goal = Observation(
        image=np.full((64, 64, 3), 9, np.uint8),
        step=GOAL_STEP,
        privileged=Privileged(boxes={"end_effector": _box(40, 36), "cup": _box(40, 40)}),
    )

    def answers(ask_goal: bool) -> tuple[list[object], list[Localization]]:
        vlm = SyntheticVLM("flat", "gpt4o", seed=3, sight=SIGHT)
        out: list[object] = []
        goals: list[Localization] = []
        for step in range(1, 20):
            out += [vlm.propose_direction(_obs(step, boxes), PRESS, SPACE)]
            out += [vlm.localize(_obs(step, boxes), PRESS)]
            if ask_goal:
                goals.append(vlm.localize(goal, PRESS))
        return out, goals

    plain, _ = answers(False)
    asked, goals = answers(True)
    assert asked == plain
    assert all(g == goals[0] for g in goals) and goals[0].subgoal_name == "cup"
    assert goals[0].end_effector is not None and not goals[0].privileged
    assert abs(goals[0].end_effector.center[1] - 36) < 6  # the goal's hand, not the episode's
    exact = SyntheticVLM("flat", "perfect", sight=SIGHT).localize(goal, PRESS)
    assert exact.end_effector == _box(40, 36) and exact.subgoal == _box(40, 40)
