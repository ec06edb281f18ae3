"""The block board's words for blocks and areas, and how an instruction is read into mentions.

The vocabulary (colours, shapes and their synonyms, area words, verbs, negations, relations) and
the readers that find the blocks and areas an instruction mentions, which of its words a negation
covers, and the relation said before a block. The rules they follow are told in the docstring of
`vlmpc.worlds.board.instructions`, whose `parse_instruction` turns these mentions into a goal.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from vlmpc.language import Family, Thing, Vocabulary

__all__ = ["COLOURS", "VOCABULARY"]

# ---- vocabulary -----------------------------------------------------------------------------

COLOURS = ("red", "blue", "green", "yellow")


def _words(text: str) -> set[str]:
    return set(text.split())


_OTHER_COLOURS = _words("purple orange pink black white grey gray brown cyan")
# shape word -> shape; plurals too, for "all the moons" (refused as no task)
_SHAPES = {
    w: shape
    for shape, said in {
        "moon": "moon moons crescent crescents",
        "pentagon": "pentagon pentagons",
        "cube": "cube cubes square squares box",
        "star": "star stars",
    }.items()
    for w in said.split()
}
_OTHER_SHAPES = _words("circle triangle hexagon heart ball sphere cylinder")
GENERIC = _words("block blocks piece pieces object objects shape shapes one ones")
PLURAL = _words("blocks pieces objects shapes ones")
_SKIP_IN_BLOCK = _words("coloured colored crescent half")  # "red crescent moon", "red half moon"

_VERTICAL = {"top": "top", "upper": "top", "bottom": "bottom", "lower": "bottom"}
_HORIZONTAL = {"left": "left", "right": "right"}
_MIDDLE = _words("center centre middle central")
_AREA_NOUNS = _words("corner side edge area part half end region zone section quadrant spot")
_FILLER_IN_AREA = _words("hand most far very")  # "left hand side", "top most", "far left"
_SURFACES = _words("board table workspace surface tabletop")
DIRECTIONS = _words(
    "up down upward upwards downward downwards forward forwards backward backwards north south "
    "east west"
)
_VERBS = _words(
    "push move slide put place bring pull drag shove nudge get set separate touch hit knock "
    "disturb bump spread scatter distribute take shift leave keep make position"
)
_CLAUSE_NEGATIONS = _words("never avoid avoiding without ignore except excluding")
# "anywhere but / except / other than X": X is where not to go ("but" would end the clause)
_ANYWHERE = _words("anywhere everywhere somewhere elsewhere anyplace")
_BUT = _words("but except other besides save apart")
_STAY = ("alone", "where it is", "in place", "untouched", "as it is", "as is", "still", "there",
         "where they are", "be")  # fmt: skip
DISTINCT = _words("different distinct separate own unique individual various")
AREA_SET_NOUNS = _words(
    "area areas region regions zone zones place places spot spots location locations part parts "
    "position positions section sections"
)
CORNERISH = _words("corner corners side sides edge edges quadrant quadrants")

# (words, kind), longest first: a block said right after these words is the reference block.
_RELATIONS: list[tuple[tuple[str, ...], str]] = sorted(
    (
        (tuple(phrase.split()), kind)
        for kind, phrases in {
            "separate": "away from|far from|farther from|further from|apart from|from",
            "stack": "on top of|onto|on",
            "near": "right next to|next to|close to|closer to|adjacent to|up to|beside|besides|"
            "near|nearer|by|alongside|against|touching|with|toward|towards|into|to",
            "relative": "left of|right of|above|below|under|underneath|behind|in front of",
        }.items()
        for phrase in phrases.split("|")
    ),
    key=lambda r: -len(r[0]),
)
SEPARATE_WORDS = _words("separate apart split distance")
TOGETHER_WORDS = _words("together touch touches meet meets join adjacent")
_NOT_AFTER_RIGHT = _words("now away here there next by beside against into up at on onto in over")
_DETERMINERS = _words("the a an this that its their your")
_AREA_PREPOSITIONS = _words("to in into toward towards at on onto inside over")
_CLAUSE_MARKS = _words("| but then while yet so instead")
_RELATION_WORDS = {w for words, _ in _RELATIONS for w in words}
_FILLERS = _words(
    "so it they them sure no two four eight share shares should must make go there here where "
    "is as are be been of out at what way anything other than up which whole single between"
)

# The words the board knows, for the shared check of `vlmpc.language` (each word of an
# instruction must be one of them); which block goes where is read by `read_mentions` below.
_BLOCKS = Thing(
    "block",
    nouns=tuple(sorted(set(_SHAPES) | GENERIC | _OTHER_SHAPES | _SKIP_IN_BLOCK)),
    adjectives={c: (c,) for c in (*COLOURS, *sorted(_OTHER_COLOURS))},
)
_AREAS = Thing(
    "area",
    nouns=tuple(sorted(_AREA_NOUNS | CORNERISH | AREA_SET_NOUNS)),
    adjectives={
        **{w: (w,) for w in (*_VERTICAL, *_HORIZONTAL, *sorted(_MIDDLE))},
        "filler": tuple(sorted(_FILLER_IN_AREA)),
    },
)
_SURFACE = Thing("board", nouns=tuple(sorted(_SURFACES)))
_BOARD_VERBS = tuple(sorted(_VERBS))
VOCABULARY = Vocabulary(
    world="board",
    things=(_BLOCKS, _AREAS, _SURFACE),
    families=(
        Family("block_to_area", verbs=_BOARD_VERBS, things=("block", "area"), extras=("board",)),
        Family("block_to_block", verbs=_BOARD_VERBS, things=("block",), extras=("board",)),
        Family("separate", verbs=_BOARD_VERBS, things=("block",), extras=("board",)),
        Family("all_to_areas", verbs=_BOARD_VERBS, things=("block", "area"), extras=("board",)),
    ),
    summary=(
        "push the <red|blue|green|yellow> <moon|pentagon|cube|star> to an area of the board "
        "(top left corner, bottom, center, …), next to or away from another block, or every "
        "block to a different area"
    ),
    prepositions=tuple(sorted(_AREA_PREPOSITIONS | _RELATION_WORDS)),
    fillers=tuple(
        sorted(
            _DETERMINERS
            | _FILLERS
            | _ANYWHERE
            | _BUT
            | _CLAUSE_MARKS - {"|"}
            | DISTINCT
            | SEPARATE_WORDS
            | TOGETHER_WORDS
            | _NOT_AFTER_RIGHT
            | {w for s in _STAY for w in s.split()}
            | _words("all every each except excluding")
        )
    ),
    known=tuple(sorted(DIRECTIONS)),
    negations=tuple(sorted(_CLAUSE_NEGATIONS | _words("leave keep dont"))),
)


# ---- mentions -------------------------------------------------------------------------------


@dataclass
class Mention:
    """A block or area said in the instruction: tokens [start, end), its value or a problem."""

    start: int
    end: int
    text: str
    value: str | None = None  # "red_moon" / "top_left"
    problem: str | None = None  # why it names no single block / area
    source: bool = False  # an area after "from": where a block starts


@dataclass
class Reading:
    tokens: list[str]
    blocks: list[Mention] = field(default_factory=list)
    areas: list[Mention] = field(default_factory=list)
    negated: list[bool] = field(default_factory=list)


def _normalise(text: str) -> list[str]:
    """Lower-case word tokens, "|" at clause punctuation; "n't" becomes "not"."""
    t = text.lower().replace("’", "'")
    t = re.sub(r"\bcan't\b", "can not", t)
    t = re.sub(r"\bwon't\b", "will not", t)
    t = re.sub(r"n't\b", " not", t)
    t = t.replace("-", " ")
    t = re.sub(r"[,;:.!?()]+", " | ", t)
    t = re.sub(r"[^a-z| ]+", " ", t)
    return t.split()


def _block_at(tokens: list[str], i: int) -> Mention | None:
    """The block mention starting at token i, if one does."""
    word = tokens[i]
    if word in COLOURS or word in _OTHER_COLOURS:
        j = i + 1
        while j < len(tokens) and tokens[j] in _SKIP_IN_BLOCK:
            j += 1
        # "red crescent" (the skip list holds "crescent" for "red crescent moon")
        if j < len(tokens) and (tokens[j] in _SHAPES or tokens[j] in _OTHER_SHAPES):
            shape_word = tokens[j]
        elif j > i + 1 and tokens[j - 1] == "crescent":
            j, shape_word = j - 1, "crescent"
        elif j < len(tokens) and tokens[j] in GENERIC:
            phrase = " ".join(tokens[i : j + 1])
            return Mention(i, j + 1, phrase, problem=f"{phrase!r} gives a colour but no shape")
        else:
            return None
        phrase = " ".join(tokens[i : j + 1])
        if word in _OTHER_COLOURS:
            return Mention(i, j + 1, phrase, problem=f"{phrase!r}: no block is {word}")
        if shape_word in _OTHER_SHAPES:
            return Mention(i, j + 1, phrase, problem=f"{phrase!r}: no block is a {shape_word}")
        return Mention(i, j + 1, phrase, f"{word}_{_SHAPES[shape_word]}")
    if word in ("crescent", "half") and i + 1 < len(tokens) and tokens[i + 1] in ("moon", "moons"):
        phrase = f"{word} {tokens[i + 1]}"  # "the crescent moon": a shape, no colour
        return Mention(i, i + 2, phrase, problem=f"{phrase!r} gives a shape but no colour")
    if word in _SHAPES:
        before = tokens[i - 1] if i > 0 else ""
        if word in ("square", "box") and (
            before in _VERTICAL or before in _HORIZONTAL or before in _MIDDLE
        ):
            return None  # "the top left square": a place, read as an area
        return Mention(i, i + 1, word, problem=f"{word!r} gives a shape but no colour")
    return None


def _area_at(tokens: list[str], i: int) -> Mention | None:
    """The area mention starting at token i, if one does (see board.instructions)."""
    j = i
    vertical: str | None = None
    horizontal: str | None = None
    middle, words = 0, 0
    while j < len(tokens):
        w = tokens[j]
        if w in _VERTICAL and vertical is None:
            vertical = _VERTICAL[w]
        elif w in _HORIZONTAL and horizontal is None:
            horizontal = _HORIZONTAL[w]
        elif w in _MIDDLE and middle < 2:
            middle += 1
        elif (w in _FILLER_IN_AREA and words > 0) or (w == "far" and words == 0):
            pass
        else:
            break
        words += w not in _FILLER_IN_AREA
        j += 1
    if words == 0:
        return None
    nxt = tokens[j] if j < len(tokens) else ""
    before = tokens[i - 1] if i > 0 else ""
    placed = before in _DETERMINERS or before in _AREA_PREPOSITIONS
    if words == 1 and tokens[j - 1] == "right" and nxt in _NOT_AFTER_RIGHT and not placed:
        return None  # "right now", "right next to", "right away": no place
    if nxt in COLOURS or nxt in GENERIC or (nxt in _SHAPES and nxt not in ("square", "box")):
        return None  # "the left block": a block said by its place (refused with the blocks)
    noun = None
    if nxt in _AREA_NOUNS or nxt in CORNERISH or nxt in ("square", "box"):
        noun = nxt
        j += 1
    if j < len(tokens) and tokens[j] == "of":
        k = j + 1
        if k < len(tokens) and tokens[k] in _DETERMINERS:
            k += 1
        if k < len(tokens) and tokens[k] in _SURFACES:
            j = k + 1  # "… of the board"
        elif noun is None:
            return None  # "left of the blue cube", "on top of": relations, read with the blocks
    text = " ".join(tokens[i:j])
    # a part not said is the middle: "top" is the top centre, "left" the centre left
    v, h = vertical or "center", horizontal or "center"
    if noun in ("corner", "corners") and "center" in (v, h):
        return Mention(i, j, text, problem=f"{text!r} is no single corner")
    if v == "center":
        area = "center" if h == "center" else f"center_{h}"
    else:
        area = v if h == "center" else f"{v}_{h}"
    return Mention(i, j, text, area, source=_is_source(tokens, i))


def _is_source(tokens: list[str], i: int) -> bool:
    """An area said after "from" or "out of" ("out of the top left"): where a block starts."""
    k = i - 1 if i > 0 and tokens[i - 1] in _DETERMINERS else i
    return (k > 0 and tokens[k - 1] == "from") or tokens[max(k - 2, 0) : k] == ["out", "of"]


def _clause_ends(tokens: list[str], i: int) -> int:
    """Where the clause of token i ends: punctuation, "but", "then", …, or "and" / "or" before a
    verb or a negation (so "pull the red moon and the blue cube apart" stays one clause)."""
    for j in range(i + 1, len(tokens)):
        if tokens[j] in _CLAUSE_MARKS:
            return j
        nxt = tokens[j + 1] if j + 1 < len(tokens) else ""
        if tokens[j] in ("and", "or") and (nxt in _VERBS or nxt in _words("do not never please")):
            return j
    return len(tokens)


def _clause_start(tokens: list[str], i: int) -> int:
    j = i
    while j > 0 and tokens[j - 1] not in _CLAUSE_MARKS:
        j -= 1
    return j


def _negated(tokens: list[str]) -> list[bool]:
    """Per token: does a negation cover it (see board.instructions)."""
    neg = [False] * len(tokens)
    i = 0
    while i < len(tokens):
        w, nxt = tokens[i], tokens[i + 1] if i + 1 < len(tokens) else ""
        start, end = i, i + 1
        if w in _CLAUSE_NEGATIONS or (w == "not" and nxt in _VERBS | {"to"}):
            end = _clause_ends(tokens, i)
        elif w == "not" and nxt in ("be", "get", "been"):  # "the red moon must not be moved"
            start, end = _clause_start(tokens, i), _clause_ends(tokens, i)
        elif w in ("leave", "keep"):
            rest = " ".join(tokens[i + 1 : _clause_ends(tokens, i)])
            if any(re.search(rf"\b{s}\b", rest) for s in _STAY):
                end = _clause_ends(tokens, i)
        elif w == "not" or (w in _ANYWHERE and nxt in _BUT):
            # "not the red moon", "not the top left", "anywhere but the top left": that
            # mention only
            while end < len(tokens) and tokens[end] != "|":
                hit = _block_at(tokens, end) or _area_at(tokens, end)
                if hit is not None:
                    end = hit.end
                    break
                end += 1
        if end > i + 1 or w == "not" or (w in _ANYWHERE and nxt in _BUT):
            for k in range(start, end):
                neg[k] = True
            i = end
        else:
            i += 1
    return neg


def read_mentions(text: str) -> Reading:
    tokens = _normalise(text)
    reading = Reading(tokens, negated=_negated(tokens))
    i = 0
    while i < len(tokens):
        hit = _block_at(tokens, i)
        if hit is not None:
            reading.blocks.append(hit)
            i = hit.end
            continue
        area = _area_at(tokens, i)
        if area is not None:
            reading.areas.append(area)
            i = area.end
            continue
        i += 1
    return reading


def relation_before(tokens: list[str], start: int) -> str | None:
    """The relation said right before a block mention at ``start`` (skipping "the")."""
    k = start
    if k > 0 and tokens[k - 1] in _DETERMINERS:
        k -= 1
    for words, kind in _RELATIONS:
        n = len(words)
        if k >= n and tuple(tokens[k - n : k]) == words:
            return kind
    return None
