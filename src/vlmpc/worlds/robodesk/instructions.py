"""Reading RoboDesk instructions: which of the seven tasks a free instruction asks for.

Its vocabulary (`VOCABULARY`) is read by the shared parser `vlmpc.language`, which finds the
objects an instruction names and what it asks of them, in any word order, with or without
articles and politeness, with inflections ("pressed") and punctuation:

- **buttons**: a colour (red, green, blue) with "button" / "switch" / "key", or a colour with a
  pressing verb (press, push, hit, tap, click, …) and no other object: "press the red button",
  "hit green", "push the blue switch" → push_red / push_green / push_blue;
- **the sliding door** on the shelf: "door", "panel", "slider", "cabinet", "cupboard",
  "sliding …" or "the slide": "open the sliding door", "slide the panel to the right" →
  open_slide; closing it or sliding it left is refused (the task opens it to the right);
- **the drawer**: "pull the drawer out", "open the drawer" → open_drawer; "close / shut the
  drawer", "push the drawer in" are refused;
- **the blocks**: "block" / "cube" / "brick" / "box" with upright words (upright, standing,
  tall, vertical) or flat ones (flat, lying, horizontal), and where it goes: "off" / "onto the
  floor" / "over the edge": "knock the upright block off the desk" → upright_block_off_table.

Refused, each with one line saying what was not understood: a word outside the vocabulary
(named), an instruction that names nothing RoboDesk has, a button without a colour, a block
without upright/flat or without "off the table", two tasks at once, and negations ("don't press
the red button": no task says what not to do).
"""

from __future__ import annotations

from vlmpc.language import Family, Reading, Thing, Vocabulary, parse, phrases

__all__ = ["VOCABULARY", "task_for_instruction"]

_COLOURS = ("red", "green", "blue")
_OTHER_COLOURS = phrases("yellow, orange, purple, pink, white, black, brown, grey, gray, violet")
_PRESS = phrases(
    "press, push, hit, tap, click, punch, depress, activate, smash, poke, trigger, press down, "
    "push down"
)
_UPRIGHT = ("upright", "standing", "tall", "vertical", "erect", "stood")
_FLAT = ("flat", "lying", "horizontal", "laid")
_OFF = ("off", "floor", "ground", "edge", "overboard")
_CLOSE = ("close", "shut")
_TASK_WORDS = (
    "press the red / green / blue button, open the sliding door, open the drawer, push the "
    "upright / flat block off the table"
)

THINGS = (
    Thing("button", nouns=("button", "switch", "key"), adjectives={c: (c,) for c in _COLOURS}),
    Thing(
        "slide",
        nouns=("door", "panel", "slider", "cabinet", "cupboard", "shutter", "shelf", "slide"),
        adjectives={"sliding": ("sliding",)},
    ),
    Thing("drawer", nouns=("drawer",)),
    Thing(
        "block",
        nouns=("block", "cube", "brick", "box"),
        adjectives={"upright": _UPRIGHT, "flat": _FLAT},
    ),
    Thing("desk", nouns=("desk", "table")),
    Thing("floor", nouns=("floor", "ground", "edge")),
)

_OPEN = phrases("open, open up, slide, slide open, pull, pull open, pull out, drag, get")
_BLOCK_VERBS = phrases("push, knock, shove, nudge, drop, throw, take, move, tip, remove, get, put")
FAMILIES = (
    *(
        Family(f"push_{c}", verbs=_PRESS, things=("button",), properties=(c,), extras=("desk",))
        for c in _COLOURS
    ),
    Family(
        "open_slide",
        verbs=(*_OPEN, *phrases("push, move, shove, nudge")),
        things=("slide",),
        extras=("desk",),
    ),
    Family(
        "open_drawer",
        verbs=_OPEN,
        things=("drawer",),
        extras=("desk",),
    ),
    *(
        Family(
            f"{which}_block_off_table",
            verbs=_BLOCK_VERBS,
            things=("block",),
            properties=(which,),
            extras=("desk", "floor"),
            needs=_OFF,
        )
        for which in ("upright", "flat")
    ),
)


def _closes(reading: Reading) -> str | None:
    """The drawer and the door are opened by their tasks; closing either is refused."""
    words = reading.words
    if "drawer" in reading.things and (
        words & set(_CLOSE) or ("in" in words and not words & {"open", "out"})
    ):
        return "asks to close the drawer; the RoboDesk task opens it"
    if "slide" in reading.things:
        if words & set(_CLOSE):
            return "asks to close the sliding door; the RoboDesk task opens it"
        if "left" in words and "right" not in words:
            return "slides the door to the left; the RoboDesk task opens it to the right"
    return None


def _which_block(reading: Reading) -> str | None:
    """A block needs upright or flat, and where it goes (off the table)."""
    if "block" not in reading.nouns:
        return None
    upright, flat = "upright" in reading.properties, "flat" in reading.properties
    if upright == flat:
        which = "both the upright and the flat block" if upright else "no single block"
        return f"names {which}; say the upright block or the flat block"
    if not reading.words & set(_OFF):
        return "does not say where the block goes; the RoboDesk tasks push it off the table"
    return None


def _which_button(reading: Reading) -> str | None:
    """A button needs its colour; a colour alone needs a pressing verb."""
    colours = reading.properties & set(_COLOURS)
    if "button" in reading.nouns and not colours:
        wrong = [w for w in reading.tokens if w in _OTHER_COLOURS]
        said = f"there is no {wrong[0]} button; " if wrong else ""
        return f"does not say which button ({said}red, green or blue)"
    if colours and not reading.verbs and not reading.nouns:
        return f"names a colour but no object; it reads {_TASK_WORDS}"
    return None


VOCABULARY = Vocabulary(
    world="RoboDesk",
    things=THINGS,
    families=FAMILIES,
    summary=_TASK_WORDS,
    prepositions=phrases("out, in, to, into, onto, of, on, from, up, down, over, with, for, off"),
    fillers=("right", "all", "way", "gently", "fully"),
    known=(*_OTHER_COLOURS, *_CLOSE, "left"),
    negations=("avoid", "without", "dont"),
    rules=(_closes, _which_block, _which_button),
)


def task_for_instruction(text: str) -> str:
    """The RoboDesk task an instruction asks for (see the module docstring for what it reads).

    Args:
        text: the instruction, in any case and punctuation.

    Returns:
        One of `vlmpc.worlds.robodesk.tasks.TASKS`.

    Raises:
        vlmpc.language.InstructionError: a ValueError of one line saying what was not
            understood.
    """
    return parse(text, VOCABULARY)
