"""The UR5 tabletop's instruction parser: 40 paraphrases per task, refusals that name the word."""

from __future__ import annotations

from collections import Counter

import pytest

from vlmpc.worlds.ur5_table.instructions import VOCABULARY, task_for_instruction
from vlmpc.worlds.ur5_table.tasks import TASKS, TEMPLATES

GRASP = [
    "grasp the towel",
    "pick up the towel",
    "grab the towel and lift it",
    "lift the towel off the table",
    "Pick up the cloth.",
    "pick the towel up",
    "please grab the rag",
    "can you pick up the towel?",
    "Could you lift the cloth off the table, please?",
    "take the towel",
    "hold the towel",
    "grip the napkin",
    "seize the dishcloth",
    "raise the towel",
    "lift up the towel",
    "the towel: pick it up",
    "the towel, grab it",
    "grab towel",
    "GRASP THE TOWEL!",
    "pick the red towel up off the table",
    "take hold of the tea towel",
    "get hold of the kitchen towel",
    "lift the cloth up from the table",
    "grasp the washcloth with the gripper",
    "pick up the dish towel with your fingers",
    "fetch the towel",
    "collect the rag from the table",
    "grab the soft towel",
    "I want you to pick up the towel",
    "I need the towel lifted",
    "towel: grasp",
    "pick up the folded cloth",
    "hold up the towel",
    "would you grab the hand towel",
    "lifting the towel",
    "grabbing the rag off the tabletop",
    "clutch the towel",
    "please, robot, pick up the towel",
    "just grab the towel now",
    "pick the cleaning cloth up from the surface",
]
PUT = [
    "put the banana in the bowl",
    "place the banana into the bowl",
    "pick up the banana and drop it in the bowl",
    "move the banana into the bowl",
    "put the banana into the bowl",
    "drop the banana in the bowl",
    "place the banana inside the bowl",
    "set the banana in the bowl",
    "put the banana onto the bowl",
    "Put the banana in the bowl, please.",
    "can you put the banana in the bowl?",
    "into the bowl, put the banana",
    "in the bowl: the banana",
    "the banana goes in the bowl",
    "drop the fruit in the dish",
    "transfer the banana to the bowl",
    "bring the banana to the bowl",
    "carry the banana over to the bowl",
    "grab the banana and place it in the bowl",
    "take the banana and put it into the bowl",
    "lift the banana and drop it into the bowl",
    "pick the banana up and set it down in the bowl",
    "put down the banana in the bowl",
    "place the yellow banana in the white bowl",
    "deposit the banana in the bowl",
    "lay the banana in the basin",
    "toss the banana into the bowl",
    "get the banana into the bowl",
    "put the ripe banana in the fruit bowl",
    "move the banana from the table into the bowl",
    "banana in bowl",
    "BANANA INTO THE BOWL!",
    "put banana into bowl",
    "placing the banana in the bowl",
    "I want the banana put in the bowl",
    "could you kindly drop the banana into the bowl",
    "pick up the banana, then put it in the bowl",
    "the bowl: put the banana in it",
    "grasp the banana with the gripper and release it inside the bowl",
    "load the banana into the bowl",
]
LAMP = [
    "turn on the lamp",
    "switch the lamp on",
    "press the lamp's switch to turn it on",
    "light up the lamp",
    "switch on the lamp",
    "turn the lamp on",
    "Turn on the light.",
    "switch on the light",
    "switch the light on",
    "please turn on the lamp",
    "can you switch the lamp on?",
    "light the lamp",
    "press the lamp switch",
    "press the switch on the lamp",
    "push the button of the lamp",
    "hit the light switch",
    "activate the lamp",
    "power on the lamp",
    "power the lamp on",
    "flip on the lamp",
    "illuminate the lamp",
    "turn on the desk lamp",
    "switch on the table lamp",
    "press the power button of the lamp",
    "tap the lamp's switch",
    "click the lamp switch to turn the light on",
    "the lamp: turn it on",
    "lamp on",
    "LAMP ON!",
    "turn lamp on",
    "could you please turn on the lamp",
    "turning on the lamp",
    "I want the lamp switched on",
    "press down the switch of the lamp",
    "push down on the lamp's button",
    "turn the light on with the gripper",
    "push the lamp switch to light the lamp",
    "switch the light bulb on",
    "just switch the lamp on now",
    "would you light up the desk lamp",
]
WIPE = [
    "wipe the water with the towel",
    "use the towel to wipe up the water, avoiding the bottle",
    "clean the spilled water with the towel",
    "take the towel and wipe the water off the table",
    "clean the spill with the cloth",
    "wipe the water",
    "wipe up the spill",
    "mop up the water with the rag",
    "clean up the puddle",
    "dry the water with the towel",
    "soak up the water with the cloth",
    "wipe the spill off the table",
    "please wipe the water with the towel",
    "can you clean the spill?",
    "Wipe up the water, avoiding the bottle.",
    "wipe the water without knocking over the bottle",
    "wipe the water without touching the bottle",
    "clean the water spill with the towel and avoid the bottle",
    "use the towel to clean the spill",
    "grab the towel and mop up the puddle",
    "pick up the cloth and wipe the water",
    "with the towel, wipe the water",
    "the spill: wipe it up with the towel",
    "scrub the stain with the rag",
    "rub the wet spot with the cloth",
    "absorb the liquid with the towel",
    "remove the water from the table with the towel",
    "clear up the spillage",
    "wipe away the spilt water",
    "wipe the wet patch using the towel",
    "sop up the puddle with the napkin",
    "clean the mess off the tabletop",
    "wipe water with towel",
    "WIPE THE WATER!",
    "wiping the water with the cloth",
    "I want the water wiped up",
    "clean up the spilled water, going around the bottle",
    "steer clear of the bottle and wipe the water",
    "wipe the water near the bottle with the towel",
    "use the cloth to wipe off the spill on the table",
]
TABLE = (
    [(t, "grasp_towel") for t in GRASP]
    + [(t, "put_banana") for t in PUT]
    + [(t, "turn_on_lamp") for t in LAMP]
    + [(t, "wipe_water") for t in WIPE]
)

REFUSALS: list[tuple[str, str]] = [
    ("fold the towel", "did not understand 'fold'"),
    ("put the banana next to the bowl", "did not understand 'next'"),
    ("put the banana under the bowl", "did not understand 'under'"),
    ("make me a sandwich", "names no ur5_table task (did not understand 'make', 'sandwich'"),
    ("", "names no ur5_table task"),
    ("please", "names no ur5_table task: no object, no action"),
    ("put the banana", "put_banana would need the bowl"),
    ("move the bowl", "put_banana would need the banana"),
    ("turn off the lamp", "asks to turn something off"),
    ("switch the lamp off", "asks to turn something off"),
    ("don't knock over the bottle", "says what not to do ('not')"),
    ("never wipe the water", "says what not to do ('never')"),
    ("put the banana in the bowl and turn on the lamp", "asks for 2 tasks at once"),
    ("grab the towel and the banana", "reads as grasp_towel, but"),
    ("put the banana in the bowl with the towel", "it matches grasp_towel, put_banana"),
    ("wipe the banana", "wipe_water would need the water"),
    ("turn the lamp on in the bowl", "turn_on_lamp does not act on the bowl"),
    ("put the bowl in the banana", "put_banana takes 'in' the bowl, not the banana"),
    ("drop the bowl into the banana", "put_banana takes 'into' the bowl, not the banana"),
    ("wipe the towel with the water", "takes 'with' the towel or the gripper, not the water"),
]


@pytest.mark.parametrize(("text", "task"), TABLE)
def test_paraphrase_table(text, task):
    assert task_for_instruction(text) == task


@pytest.mark.parametrize(("text", "message"), REFUSALS)
def test_refusals_say_what_was_not_understood(text, message):
    with pytest.raises(ValueError) as err:
        task_for_instruction(text)
    said = str(err.value)
    assert message in said, said
    assert said.startswith(f"instruction {text!r} ") and "\n" not in said


def test_the_table_has_40_distinct_paraphrases_per_task_and_the_templates_parse():
    counts = Counter(task for _, task in TABLE)
    assert set(counts) == set(TASKS) and min(counts.values()) >= 40
    assert len({text for text, _ in TABLE}) == len(TABLE)
    for task, options in TEMPLATES.items():
        assert all(task_for_instruction(o) == task for o in options)


def test_the_issue_sentences_parse():
    assert task_for_instruction("put the banana into the bowl") == "put_banana"
    assert task_for_instruction("clean the spill with the cloth") == "wipe_water"


def test_the_vocabulary_names_the_tasks_of_the_world():
    assert tuple(f.task for f in VOCABULARY.families) == TASKS


def test_a_free_instruction_chooses_the_task_of_a_run():
    from vlmpc.evaluation.options import EpisodeConfig

    assert EpisodeConfig(env="ur5_table", instruction="put the banana into the bowl").task == (
        "put_banana"
    )
    config = EpisodeConfig(env="ur5_table", instruction="clean the spill with the cloth")
    assert config.task == "wipe_water"


def test_the_cli_refuses_an_unknown_word_in_one_line_with_exit_2(capsys):
    from vlmpc.cli import main

    assert main(["run", "--env", "ur5_table", "--instruction", "fold the towel"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert "did not understand 'fold'" in err and "it reads grasp the towel" in err
