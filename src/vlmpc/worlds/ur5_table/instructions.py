"""Reading the UR5 tabletop's instructions: its vocabulary for the shared parser `vlmpc.language`.

`task_for_instruction` reads an instruction into one of the four tasks, in any word order, with
synonyms, articles and politeness ("please", "can you"), inflections and punctuation:

- **grasp_towel**: a grasping verb (grasp, grab, pick up, lift, hold, take, raise, …) and the
  towel (towel, cloth, rag, napkin, dishcloth, tea towel, …): "pick the cloth up";
- **put_banana**: a placing verb (put, place, drop, move, set, transfer, …, or a grasping one)
  with the banana and the bowl, "in" / "into" / "inside" / "onto" / "on" / "to":
  "put the banana into the bowl", "drop the fruit in the dish";
- **turn_on_lamp**: "turn on" / "switch on" (the particle may come later: "switch the lamp
  on"), light (up), power on, activate, press, … with the lamp (lamp, light, desk lamp, its
  switch or button): "press the lamp's switch";
- **wipe_water**: wipe, clean (up), mop (up), dry, soak up, scrub, … with the water (water,
  spill, puddle, liquid, mess, …), the towel as the tool and the bottle as what to avoid:
  "clean the spill with the cloth", "use the rag to mop up the puddle, avoiding the bottle".

Refused, each with one line: a word outside this vocabulary (named, with what the world reads),
a negation ("don't touch the bottle": a task is one thing to do), "turn / switch … off" (the
lamp task turns it on), two tasks at once, an instruction that misses what its task needs
("put the banana" names no bowl), and one whose roles are swapped ("put the bowl in the banana":
what goes in goes in the bowl; "wipe the towel with the water": one wipes with the towel).
The task names are those of `vlmpc.worlds.ur5_table.tasks.TASKS` (a test checks that they
agree; this module imports nothing of the world, so that tasks.py can import it).
"""

from __future__ import annotations

from vlmpc.language import PARTICLE_GAP, Family, Reading, Thing, Vocabulary, parse, phrases

__all__ = ["VOCABULARY", "task_for_instruction"]

# what a hand does before it places or wipes: every family of the table takes these verbs
_GRASPING = phrases(
    "grasp, grab, pick up, pick, lift, lift up, hold, hold up, take, take hold of, get hold of, "
    "seize, raise, grip, clutch, get, fetch, collect"
)


def _roles(prepositions: str, things: tuple[str, ...]) -> dict[str, tuple[str, ...]]:
    return {p: things for p in phrases(prepositions)}


# a hand acts "with" the gripper (or the towel, when it wipes), never with the banana
_WITH_GRIPPER = _roles("with", ("gripper",))

THINGS = (
    Thing(
        "towel",
        nouns=phrases(
            "towel, cloth, rag, napkin, dishcloth, washcloth, tea towel, dish towel, "
            "kitchen towel, hand towel, cleaning cloth"
        ),
        adjectives={"red": ("red", "pink"), "soft": ("soft",), "folded": ("folded",)},
    ),
    Thing(
        "banana", nouns=("banana", "fruit"), adjectives={"yellow": ("yellow",), "ripe": ("ripe",)}
    ),
    Thing("bowl", nouns=phrases("bowl, dish, basin, fruit bowl"), adjectives={"white": ("white",)}),
    Thing(
        "lamp",
        nouns=phrases(
            "lamp, light, desk lamp, table lamp, light switch, lamp switch, switch, button, "
            "bulb, light bulb, power button"
        ),
    ),
    Thing(
        "water",
        nouns=phrases(
            "water, spill, spillage, puddle, liquid, mess, stain, patch, wet spot, wet patch, "
            "wet area, water spill, pool of water"
        ),
        adjectives={"spilled": ("spilled", "spilt"), "wet": ("wet",), "blue": ("blue",)},
    ),
    Thing("bottle", nouns=("bottle", "water bottle"), adjectives={"green": ("green",)}),
    Thing("table", nouns=phrases("table, tabletop, table top, surface, desk")),
    Thing("gripper", nouns=phrases("gripper, hand, fingers, jaws, claw, robot, arm")),
)

FAMILIES = (
    Family(
        "grasp_towel",
        verbs=_GRASPING,
        things=("towel",),
        extras=("table", "gripper"),
        roles=_WITH_GRIPPER,
        prepositions=phrases("off, from, of, with, to, up, into, in, on"),
    ),
    Family(
        "put_banana",
        verbs=_GRASPING
        + phrases(
            "put, place, drop, move, set, deposit, transfer, bring, carry, lay, put down, "
            "set down, place down, lay down, drop off, release, let go of, toss, load"
        ),
        things=("banana", "bowl"),
        extras=("table", "gripper"),
        roles=_roles("in, into, inside, onto, on, to", ("bowl",)) | _WITH_GRIPPER,
        prepositions=phrases("in, into, inside, onto, on, to, from, off, of, with, over"),
    ),
    Family(
        "turn_on_lamp",
        verbs=phrases(
            "turn on, switch on, light, light up, power on, power up, activate, press, push, "
            "hit, tap, click, flip on, illuminate, press down, push down"
        ),
        things=("lamp",),
        extras=("gripper", "table"),
        roles=_WITH_GRIPPER,
        prepositions=phrases("on, to, of, with"),
    ),
    Family(
        "wipe_water",
        verbs=_GRASPING
        + phrases(
            "wipe, wipe up, wipe off, wipe away, clean, clean up, mop, mop up, dry, dry up, "
            "soak up, sop up, absorb, scrub, rub, clear, clear up, remove, use, avoid, "
            "go around, steer clear of, without touching, without hitting, without knocking, "
            "knock over"
        ),
        things=("water",),
        extras=("towel", "bottle", "table", "gripper"),
        roles=_roles("with, using", ("towel", "gripper")),
        prepositions=phrases(
            "with, using, off, from, up, of, on, to, around, over, away, near, by"
        ),
    ),
)


def _turns_off(reading: Reading) -> str | None:
    """ "turn / switch / power … off": the lamp task turns the lamp on, never off."""
    toks = reading.tokens
    for i, w in enumerate(toks):
        if w in ("turn", "switch", "power") and "off" in toks[i + 1 : i + 2 + PARTICLE_GAP]:
            return "asks to turn something off; the ur5_table task turns the lamp on"
    return None


VOCABULARY = Vocabulary(
    world="ur5_table",
    things=THINGS,
    families=FAMILIES,
    summary=(
        "grasp the towel, put the banana in the bowl, turn on the lamp, wipe the water with "
        "the towel"
    ),
    prepositions=phrases(
        "in, into, inside, onto, on, to, from, off, of, with, using, up, around, over, away, "
        "near, by, out"
    ),
    fillers=phrases("there, all, carefully, gently, for, which, sitting, lying"),
    rules=(_turns_off,),
)


def task_for_instruction(text: str) -> str:
    """The UR5 tabletop task an instruction asks for (see the module docstring for what it reads).

    Args:
        text: the instruction, in any case, punctuation and word order.

    Returns:
        One of `vlmpc.worlds.ur5_table.tasks.TASKS`.

    Raises:
        vlmpc.language.InstructionError: a ValueError of one line saying what was not
            understood.
    """
    return parse(text, VOCABULARY)
