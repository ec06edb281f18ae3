"""The shared instruction parser, on a small vocabulary written here (a kitchen of two tasks and
a lookalike third, so that ambiguity can happen)."""

from __future__ import annotations

import pytest

from vlmpc.language import (
    Family,
    InstructionError,
    Reading,
    Thing,
    Vocabulary,
    check_words,
    parse,
    phrases,
    read,
    tokens,
    unknown_words,
)


def _no_cups(reading: Reading) -> str | None:
    return "says cup; this kitchen has none" if "cup" in reading.words else None


KITCHEN = Vocabulary(
    world="kitchen",
    things=(
        Thing("pan", nouns=phrases("pan, frying pan, skillet"), adjectives={"hot": ("hot",)}),
        Thing("stove", nouns=phrases("stove, hob, cooker, switch")),
        Thing("sink", nouns=("sink",)),
        Thing("egg", nouns=("egg",), adjectives={"brown": ("brown",), "white": ("white",)}),
    ),
    families=(
        Family(
            "pan_to_sink",
            verbs=phrases("put, place, move, pick up"),
            things=("pan", "sink"),
            prepositions=("in", "into"),
            roles={"in": ("sink",), "into": ("sink",)},
        ),
        Family(
            "stove_on",
            verbs=phrases("turn on, switch on, light"),
            things=("stove",),
            prepositions=(),
        ),
        Family("crack_brown", verbs=("crack",), things=("egg",), properties=("brown",)),
        Family("crack_any", verbs=("crack", "break"), things=("egg",)),
    ),
    summary="put the pan in the sink, turn on the stove, crack an egg",
    prepositions=("in", "into", "on", "off"),
    known=("cup",),
    negations=("avoid",),
    rules=(_no_cups,),
)


@pytest.mark.parametrize(
    ("text", "task"),
    [
        ("put the pan in the sink", "pan_to_sink"),
        ("Put the PAN into the sink!", "pan_to_sink"),
        ("into the sink, the frying pan", "pan_to_sink"),  # word order, a two-word noun
        ("please, can you place the skillet in the sink?", "pan_to_sink"),  # filler
        ("pick the hot pan up and put it in the sink", "pan_to_sink"),  # a particle later
        ("placing the pan in the sink", "pan_to_sink"),  # an inflection
        ("turn on the stove", "stove_on"),
        ("turn the cooker on", "stove_on"),
        ("switch the hob on", "stove_on"),  # "switch": a verb at the start
        ("switch on the switch", "stove_on"),  # the second "switch": a noun after "the"
        ("light the stove", "stove_on"),
        ("break the egg", "crack_any"),
        ("crack the egg", "crack_any"),  # crack_brown needs "brown"
    ],
)
def test_paraphrases_parse(text, task):
    assert parse(text, KITCHEN) == task


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("fry the pan in the sink", "did not understand 'fry' (it reads put the pan in"),
        ("make a cake", "names no kitchen task (did not understand 'make', 'cake'"),
        ("", "names no kitchen task (it reads"),
        ("please", "no object, no action"),
        ("don't put the pan in the sink", "says what not to do ('not')"),
        ("avoid the stove", "says what not to do ('avoid')"),
        ("put the cup in the sink", "says cup; this kitchen has none"),
        ("crack the brown egg", "is ambiguous: it matches crack_brown, crack_any"),
        ("put the pan in the sink and turn on the stove", "asks for 2 tasks at once"),
        ("put the pan on the sink", "reads as pan_to_sink, but pan_to_sink takes no 'on'"),
        ("light the pan in the sink", "pan_to_sink is not done by 'light'"),
        ("turn on the stove in the sink", "stove_on does not act on the sink"),
        ("put the pan", "pan_to_sink would need the sink"),
        ("put the sink in the hot pan", "pan_to_sink takes 'in' the sink, not the pan"),
        ("turn off the stove", "reads as stove_on, but stove_on takes no 'off'"),
    ],
)
def test_refusals_are_one_line_and_say_why(text, message):
    with pytest.raises(InstructionError) as err:
        parse(text, KITCHEN)
    said = str(err.value)
    assert message in said, said
    assert said.startswith(f"instruction {text!r} ") and "\n" not in said
    assert isinstance(err.value, ValueError)


def test_a_known_word_no_task_takes_is_refused_when_no_rule_explains_it():
    quiet = Vocabulary(
        world="kitchen",
        things=KITCHEN.things,
        families=KITCHEN.families,
        summary=KITCHEN.summary,
        prepositions=KITCHEN.prepositions,
        known=("quickly",),
    )
    with pytest.raises(InstructionError, match="says 'quickly', which no kitchen task takes"):
        parse("turn on the stove quickly", quiet)


def test_tokens_normalise_case_punctuation_contractions_and_endings():
    assert tokens("Don't PUT the pan's lid—now!") == [
        "do",
        "not",
        "put",
        "the",
        "pan",
        "lid",
        "now",
    ]
    assert tokens("pick-up") == ["pick", "up"]
    known = {"press", "wipe", "drop", "box", "berry", "place"}
    said = "pressed wiping dropped boxes berries placed dropping"
    assert tokens(said, known) == ["press", "wipe", "drop", "box", "berry", "place", "drop"]
    assert tokens("red bus", known) == ["red", "bus"]  # unknown words stay as said


def test_the_reading_says_what_was_named():
    into = read("put the pan into the sink, in a hot frying pan", KITCHEN)
    assert into.objects == {("into", "sink"), ("in", "pan")}
    r = read("switch the brown egg on, hot pan", KITCHEN)
    assert r.verbs == {"switch on"} and r.things == {"egg", "pan"}
    assert r.properties == {"brown", "hot"} and r.nouns == {"egg", "pan"}
    adjective_only = read("crack brown", KITCHEN)
    assert adjective_only.things == {"egg"} and adjective_only.nouns == frozenset()


def test_unknown_words_and_the_word_check():
    assert unknown_words("Put the pan gently in the sink, quickly", KITCHEN) == [
        "gently",
        "quickly",
    ]
    assert unknown_words("put the pans in the sink", KITCHEN) == []
    check_words("put the pan in the sink", KITCHEN)
    with pytest.raises(InstructionError, match="did not understand 'gently'"):
        check_words("put the pan gently", KITCHEN)
