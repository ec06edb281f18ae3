"""The block board's instructions through the shared word check: 40 paraphrases per task kind
that must parse to their goal, and refusals that name the word not understood."""

from __future__ import annotations

from collections import Counter

import pytest

from vlmpc.language import unknown_words
from vlmpc.worlds.board.instructions import parse_instruction
from vlmpc.worlds.board.tasks import TASK_KINDS, BoardGoal
from vlmpc.worlds.board.vocabulary import VOCABULARY


def _area(block: str, area: str) -> BoardGoal:
    return BoardGoal("block_to_area", block=block, area=area)


def _near(block: str, other: str) -> BoardGoal:
    return BoardGoal("block_to_block", block=block, other=other)


def _apart(block: str, other: str) -> BoardGoal:
    return BoardGoal("separate", block=block, other=other)


ALL = BoardGoal("all_to_areas")

TO_AREA = [
    ("push the red moon to the top left corner", _area("red_moon", "top_left")),
    ("move the blue cube to the bottom right", _area("blue_cube", "bottom_right")),
    ("slide the green star to the center of the board", _area("green_star", "center")),
    ("Push the yellow pentagon to the upper right corner.", _area("yellow_pentagon", "top_right")),
    ("please move the green star to the left side", _area("green_star", "center_left")),
    ("can you push the blue moon into the middle?", _area("blue_moon", "center")),
    ("put the green cube in the lower left corner", _area("green_cube", "bottom_left")),
    ("place the yellow star at the top", _area("yellow_star", "top")),
    ("shove the red pentagon to the right hand side", _area("red_pentagon", "center_right")),
    ("nudge the yellow star towards the bottom edge", _area("yellow_star", "bottom")),
    ("drag the blue moon to the top right", _area("blue_moon", "top_right")),
    ("bring the green cube to the centre", _area("green_cube", "center")),
    ("get the red moon to the bottom left corner of the table", _area("red_moon", "bottom_left")),
    ("the red pentagon goes to the top left", _area("red_pentagon", "top_left")),
    ("to the bottom right corner, push the green star", _area("green_star", "bottom_right")),
    ("move blue cube bottom left", _area("blue_cube", "bottom_left")),
    ("PUSH THE RED MOON TO THE LEFT", _area("red_moon", "center_left")),
    ("slide the red crescent to the top middle", _area("red_moon", "top")),
    ("push the blue square to the middle right", _area("blue_cube", "center_right")),
    ("move the blue half moon to the lower right", _area("blue_moon", "bottom_right")),
    ("position the yellow pentagon in the upper left corner", _area("yellow_pentagon", "top_left")),
    ("set the green star down in the center", _area("green_star", "center")),
    ("pushing the blue moon to the top edge", _area("blue_moon", "top")),
    ("I want the yellow pentagon in the bottom left", _area("yellow_pentagon", "bottom_left")),
    ("could you slide the yellow star to the far right?", _area("yellow_star", "center_right")),
    ("move the red moon over to the right side of the board", _area("red_moon", "center_right")),
    ("take the blue cube to the upper part of the board", _area("blue_cube", "top")),
    ("push the green star into the top left area", _area("green_star", "top_left")),
    ("shift the green cube to the bottom", _area("green_cube", "bottom")),
    ("move the red pentagon to the left edge", _area("red_pentagon", "center_left")),
    ("push the yellow star to the bottom center", _area("yellow_star", "bottom")),
    ("now push the blue moon to the top right corner", _area("blue_moon", "top_right")),
    ("just move the red moon to the middle of the table", _area("red_moon", "center")),
    ("push the blue-coloured cube to the lower edge", _area("blue_cube", "bottom")),
    ("slide the red pentagon to the right-hand side", _area("red_pentagon", "center_right")),
    ("put the green star at the bottom right corner", _area("green_star", "bottom_right")),
    ("move the yellow star from the top to the bottom", _area("yellow_star", "bottom")),
    ("in the center, place the green star", _area("green_star", "center")),
    ("push the blue moon to the upper left", _area("blue_moon", "top_left")),
    ("move the green cube towards the top right corner", _area("green_cube", "top_right")),
]
TO_BLOCK = [
    ("push the red moon next to the blue cube", _near("red_moon", "blue_cube")),
    ("move the green star to the yellow pentagon", _near("green_star", "yellow_pentagon")),
    ("put the blue moon beside the green star", _near("blue_moon", "green_star")),
    ("Push the green cube next to the blue moon.", _near("green_cube", "blue_moon")),
    ("please move the red pentagon next to the yellow star", _near("red_pentagon", "yellow_star")),
    ("can you put the green cube beside the yellow star?", _near("green_cube", "yellow_star")),
    ("slide the red pentagon close to the blue cube", _near("red_pentagon", "blue_cube")),
    ("nudge the red moon against the yellow pentagon", _near("red_moon", "yellow_pentagon")),
    ("push the green star right next to the blue moon", _near("green_star", "blue_moon")),
    ("bring the blue moon and the green cube together", _near("blue_moon", "green_cube")),
    ("move the yellow star near the red pentagon", _near("yellow_star", "red_pentagon")),
    (
        "place the yellow pentagon adjacent to the green star",
        _near("yellow_pentagon", "green_star"),
    ),
    ("push the blue cube so it touches the red pentagon", _near("blue_cube", "red_pentagon")),
    ("next to the yellow star, put the green cube", _near("green_cube", "yellow_star")),
    ("shove the blue moon up to the red moon", _near("blue_moon", "red_moon")),
    ("push the yellow pentagon towards the red moon", _near("yellow_pentagon", "red_moon")),
    ("move green star next to blue cube", _near("green_star", "blue_cube")),
    ("PUT THE YELLOW STAR BESIDE THE BLUE MOON", _near("yellow_star", "blue_moon")),
    ("push the blue crescent next to the blue square", _near("blue_moon", "blue_cube")),
    ("slide the blue half moon beside the green cube", _near("blue_moon", "green_cube")),
    ("drag the red pentagon alongside the yellow star", _near("red_pentagon", "yellow_star")),
    ("I want the green cube next to the green star", _near("green_cube", "green_star")),
    ("could you push the red pentagon against the red moon?", _near("red_pentagon", "red_moon")),
    ("get the blue moon close to the yellow pentagon", _near("blue_moon", "yellow_pentagon")),
    ("move the red moon by the blue cube", _near("red_moon", "blue_cube")),
    ("push the red moon so that it touches the green cube", _near("red_moon", "green_cube")),
    ("position the yellow star next to the blue cube", _near("yellow_star", "blue_cube")),
    ("bring the green star to the red moon", _near("green_star", "red_moon")),
    ("the green star and the blue moon should touch", _near("green_star", "blue_moon")),
    ("make the yellow pentagon touch the blue moon", _near("yellow_pentagon", "blue_moon")),
    ("join the blue cube and the red pentagon", _near("blue_cube", "red_pentagon")),
    ("nudge the green cube up against the yellow star", _near("green_cube", "yellow_star")),
    ("push the red moon toward the red pentagon", _near("red_moon", "red_pentagon")),
    ("move the yellow star beside the yellow pentagon", _near("yellow_star", "yellow_pentagon")),
    ("shift the blue moon next to the green star", _near("blue_moon", "green_star")),
    ("put the yellow pentagon near the green cube", _near("yellow_pentagon", "green_cube")),
    ("pushing the blue cube next to the blue moon", _near("blue_cube", "blue_moon")),
    ("just move the red moon next to the green star", _near("red_moon", "green_star")),
    ("slide the yellow star into the red moon", _near("yellow_star", "red_moon")),
    ("now put the blue moon beside the yellow pentagon", _near("blue_moon", "yellow_pentagon")),
]
APART = [
    ("separate the red moon from the blue cube", _apart("red_moon", "blue_cube")),
    ("pull the green star away from the yellow pentagon", _apart("green_star", "yellow_pentagon")),
    ("move the blue moon away from the green star", _apart("blue_moon", "green_star")),
    ("Push the green cube away from the blue moon.", _apart("green_cube", "blue_moon")),
    (
        "please separate the red pentagon from the yellow star",
        _apart("red_pentagon", "yellow_star"),
    ),
    ("can you move the green cube far from the yellow star?", _apart("green_cube", "yellow_star")),
    ("push the red pentagon and the blue cube apart", _apart("red_pentagon", "blue_cube")),
    ("keep the red moon away from the yellow pentagon", _apart("red_moon", "yellow_pentagon")),
    ("split up the green star and the blue moon", _apart("green_star", "blue_moon")),
    ("push the blue moon far away from the green cube", _apart("blue_moon", "green_cube")),
    ("slide the yellow star away from the red pentagon", _apart("yellow_star", "red_pentagon")),
    ("separate the yellow pentagon and the green star", _apart("yellow_pentagon", "green_star")),
    ("drag the blue cube apart from the red pentagon", _apart("blue_cube", "red_pentagon")),
    ("move red moon away from yellow star", _apart("red_moon", "yellow_star")),
    ("PULL THE YELLOW STAR AWAY FROM THE BLUE MOON", _apart("yellow_star", "blue_moon")),
    ("push the blue crescent away from the blue square", _apart("blue_moon", "blue_cube")),
    ("move the blue half moon farther from the green cube", _apart("blue_moon", "green_cube")),
    ("nudge the red pentagon away from the blue cube", _apart("red_pentagon", "blue_cube")),
    ("I want the green cube away from the green star", _apart("green_cube", "green_star")),
    ("could you separate the red pentagon from the red moon?", _apart("red_pentagon", "red_moon")),
    ("get the blue moon away from the yellow pentagon", _apart("blue_moon", "yellow_pentagon")),
    ("put distance between the red moon and the blue cube", _apart("red_moon", "blue_cube")),
    ("pull the red moon and the green cube apart", _apart("red_moon", "green_cube")),
    ("shove the yellow star away from the blue cube", _apart("yellow_star", "blue_cube")),
    ("take the green star away from the red moon", _apart("green_star", "red_moon")),
    ("move the green star further from the blue moon", _apart("green_star", "blue_moon")),
    ("push the yellow pentagon away from the blue moon", _apart("yellow_pentagon", "blue_moon")),
    ("separate the blue cube from the red pentagon", _apart("blue_cube", "red_pentagon")),
    ("split the green cube and the yellow star apart", _apart("green_cube", "yellow_star")),
    ("pushing the red moon away from the red pentagon", _apart("red_moon", "red_pentagon")),
    (
        "move the yellow star away from the yellow pentagon",
        _apart("yellow_star", "yellow_pentagon"),
    ),
    ("shift the blue moon far from the green star", _apart("blue_moon", "green_star")),
    ("pull the yellow pentagon away from the green cube", _apart("yellow_pentagon", "green_cube")),
    ("just separate the blue cube from the blue moon", _apart("blue_cube", "blue_moon")),
    ("now push the red moon away from the green star", _apart("red_moon", "green_star")),
    ("slide the yellow star apart from the red moon", _apart("yellow_star", "red_moon")),
    ("keep the blue moon far from the yellow pentagon", _apart("blue_moon", "yellow_pentagon")),
    ("separate the green star and the blue cube", _apart("green_star", "blue_cube")),
    ("the green cube must go away from the blue moon", _apart("green_cube", "blue_moon")),
    ("move the red pentagon away from the green star", _apart("red_pentagon", "green_star")),
]
EVERY = [
    "move all blocks to different areas of the board",
    "push every block to a different area of the board",
    "move every block to a different area",
    "put each block in its own area",
    "put all four blocks in different areas",
    "place all of the blocks in separate areas of the table",
    "spread the blocks over distinct regions",
    "separate all the blocks into different areas",
    "make sure no two blocks share an area",
    "each block should be in a different area",
    "Move all the blocks to different areas of the board.",
    "put each block in a different area",
    "please move all blocks to different areas",
    "can you put every block in a different area?",
    "push all the blocks into different areas",
    "spread all blocks over different areas of the board",
    "place every block in a distinct area",
    "move each block to its own area of the board",
    "scatter the blocks into different areas",
    "distribute the blocks over different areas",
    "put all the blocks in different places",
    "move every piece to a different area",
    "push all pieces into separate areas",
    "every block in a different area",
    "MOVE ALL BLOCKS TO DIFFERENT AREAS",
    "all blocks to different areas, please",
    "spread the blocks over different regions of the table",
    "put every single block in a different area",
    "move all eight blocks to different areas",
    "push each block into a unique area",
    "put all of the blocks in individual areas",
    "place each of the blocks in a separate area",
    "could you move all the blocks to different spots?",
    "distribute all blocks over distinct areas of the board",
    "put all blocks in different zones",
    "move all the objects to different areas",
    "scatter all the shapes over different areas",
    "each block goes in a different area",
    "every block should go to its own area",
    "push all blocks to different positions",
]
TABLE = TO_AREA + TO_BLOCK + APART + [(text, ALL) for text in EVERY]

REFUSALS: list[tuple[str, str]] = [
    ("push the red moon to the top left quickly", "did not understand 'quickly' (it reads push"),
    ("stack the red moon on the blue cube", "did not understand 'stack'"),
    ("rotate the blue cube", "did not understand 'rotate'"),
    ("push the red moon to the top left corner of the room", "did not understand 'room'"),
]


@pytest.mark.parametrize(("text", "goal"), TABLE)
def test_paraphrase_table(text, goal):
    assert parse_instruction(text) == goal


@pytest.mark.parametrize(("text", "message"), REFUSALS)
def test_refusals_name_the_word_not_understood(text, message):
    with pytest.raises(ValueError) as err:
        parse_instruction(text)
    said = str(err.value)
    assert message in said, said
    assert said.startswith(f"instruction {text!r} ") and "\n" not in said


def test_the_table_has_40_distinct_paraphrases_per_kind():
    counts = Counter(goal.kind for _, goal in TABLE)
    assert set(counts) == set(TASK_KINDS) and min(counts.values()) >= 40
    assert len({text for text, _ in TABLE}) == len(TABLE)


def test_the_vocabulary_knows_every_word_of_the_table():
    assert [w for text, _ in TABLE for w in unknown_words(text, VOCABULARY)] == []
    assert tuple(f.task for f in VOCABULARY.families) == TASK_KINDS
