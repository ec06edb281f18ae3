"""Reading the block board's instructions: the parser (its words for blocks and areas, and the
readers of their mentions, are `vlmpc.worlds.board.vocabulary`).

`parse_instruction` turns an instruction into a `vlmpc.worlds.board.tasks.BoardGoal`, or refuses it
with a `ValueError` that says what it did not understand. It reads instructions as mentions:

- **blocks**: a colour and a shape ("red moon"); shape synonyms "crescent" / "crescent moon" /
  "half moon" (moon), "square" / "box" (cube); "red coloured moon" too. A colour or a shape alone
  ("the red block", "the crescent") does not say which block, and is refused.
- **areas**: a vertical part (top / upper, bottom / lower, center / centre / middle) and a
  horizontal one (left, right, center), in either order, with an optional noun (corner, side,
  edge, area, part, …) and "of the board / table": "upper left", "the left-hand side", "middle
  of the table", "top edge". "top corner" or "left corner" name no single area and are refused;
  an area after "from" is where a block starts, not where it goes.
- **negations**: "don't / do not / never / avoid / without …" negate the rest of their clause
  (clauses end at punctuation, "but", "then", or "and" before a new verb); "not the red moon"
  negates that mention only; "leave / keep the red moon alone / where it is / in place" too.
  What is negated is no goal: "don't touch the red moon, push the blue cube to the left" pushes
  the blue cube.
- **every / all / each**: "move all blocks to different areas", "put each block in its own
  area", "spread the blocks over distinct areas" are the all-blocks task; "every block in a
  different corner", "all blocks to the top", "every block except the red moon" are not tasks
  of the board and are refused, naming why.
- **relations**: next to / beside / near / against / together / to the <block> (one block to
  another); separate / apart / away from / far from (one block from another); "left of the blue
  cube" (a placement relative to a block) and "on top of the blue cube" (stacking) are refused.

Anything else that names exactly one block and one area is a block-to-area goal. The templates
that write instructions (`TEMPLATES`, `AREA_PHRASES`, `render_instruction`) are in board.tasks;
everything they write parses back to its goal.
"""

from __future__ import annotations

from collections.abc import Sequence

from vlmpc.language import InstructionError, check_words
from vlmpc.worlds.board.goal import BLOCKS_8, BoardGoal
from vlmpc.worlds.board.vocabulary import (
    AREA_SET_NOUNS,
    CORNERISH,
    DIRECTIONS,
    DISTINCT,
    GENERIC,
    PLURAL,
    SEPARATE_WORDS,
    TOGETHER_WORDS,
    VOCABULARY,
    Mention,
    Reading,
    read_mentions,
    relation_before,
)
from vlmpc.worlds.board.vocabulary import COLOURS as COLOURS

__all__ = ["parse_instruction"]

# ---- the parser -----------------------------------------------------------------------------

_BLOCK_FORM = "'<red|blue|green|yellow> <moon|pentagon|cube|star>'"


def _refuse(text: str, why: str) -> ValueError:
    return InstructionError(text, why)


def _is_all_form(tokens: list[str], negated: list[bool]) -> bool:
    """ "all/every/each … block(s)", or "the blocks" with a distinctness word."""
    for i, w in enumerate(tokens):
        if negated[i]:
            continue
        if w in ("all", "every", "each"):
            window = tokens[i + 1 : i + 5]
            if any(x in GENERIC or x in PLURAL for x in window):
                return True
        if w in PLURAL and (any(d in tokens for d in DISTINCT) or "no two" in " ".join(tokens)):
            return True
    return False


def _all_to_areas(text: str, r: Reading) -> BoardGoal:
    tokens = r.tokens
    positive = [b for b in r.blocks if not r.negated[b.start]]
    excepted = [b for b in r.blocks if r.negated[b.start]]
    if excepted:
        names = ", ".join(b.text for b in excepted)
        raise _refuse(
            text,
            f"keeps {names} out of 'every block'; the all-blocks task moves every block "
            "(name one block to move it alone)",
        )
    if positive:
        raise _refuse(
            text,
            f"mixes 'every block' with {positive[0].text!r}; the all-blocks task names no block",
        )
    distinct = any(w in DISTINCT for w in tokens) or "no two" in " ".join(tokens)
    target_areas = [a for a in r.areas if a.value and not a.source]
    if distinct and any(w in AREA_SET_NOUNS for w in tokens):
        return BoardGoal("all_to_areas")
    if distinct and any(w in CORNERISH for w in tokens):
        noun = next(w for w in tokens if w in CORNERISH)
        raise _refuse(
            text,
            f"asks for every block in a different {noun.rstrip('s')}; the board's all-blocks "
            "task is every block in a different area (any of its 9: corners, sides, centre): "
            "say 'different areas'",
        )
    if target_areas:
        raise _refuse(
            text,
            f"puts every block in one area ({target_areas[0].text}); the all-blocks task puts "
            "every block in a different area",
        )
    raise _refuse(
        text,
        "says what to do with every block but not where; the all-blocks task is "
        "'move all blocks to different areas of the board'",
    )


def parse_instruction(text: str) -> BoardGoal:
    """Parses an instruction into a goal (see the module docstring for what it reads).

    Args:
        text: the instruction, in any case and punctuation.

    Returns:
        The goal; ``block`` is the block that moves, ``other`` the one it moves to or from.

    Raises:
        ValueError: a one-line message saying what was not understood: no block (or a colour /
            shape alone), a block not on the board, no area or no single area, two goals at
            once, a relation the board has no task for, or an all-blocks form that is no task.
    """
    check_words(text, VOCABULARY)
    r = read_mentions(text)
    tokens, negated = r.tokens, r.negated
    if _is_all_form(tokens, negated):
        return _all_to_areas(text, r)
    positive = [b for b in r.blocks if not negated[b.start]]
    unclear = [b for b in positive if b.value is None]
    if unclear:
        problem = unclear[0].problem
        if not [b for b in positive if b.value is not None]:
            raise _refuse(text, f"names no block ({problem}); blocks are {_BLOCK_FORM}")
        raise _refuse(text, f"does not say which block ({problem}); blocks are {_BLOCK_FORM}")
    for b in positive:
        if b.value not in BLOCKS_8:
            raise _refuse(text, f"names {b.text!r}, not on this board")
    names = list(dict.fromkeys(b.value for b in positive if b.value is not None))
    if not names:
        if any(negated[b.start] for b in r.blocks):
            said = ", ".join(b.text for b in r.blocks)
            raise _refuse(text, f"says only what not to do (with {said}); name a block to move")
        raise _refuse(text, f"names no block; blocks are {_BLOCK_FORM}")
    if len(names) > 2:
        raise _refuse(text, f"names {len(names)} blocks; at most 2 expected")
    pos_words = {w for w, n in zip(tokens, negated, strict=True) if not n}
    separate_word = bool(pos_words & SEPARATE_WORDS)
    relations = {
        b.value: relation_before(tokens, b.start)
        for b in positive
        if relation_before(tokens, b.start) is not None
    }
    areas = [a for a in r.areas if not negated[a.start] and not a.source]
    if len(names) == 1:
        kinds = set(relations.values())
        if separate_word or "separate" in kinds:
            raise _refuse(text, "names one block; separating needs exactly two blocks")
        if len(positive) > 1 and kinds:
            raise _refuse(text, f"relates the {names[0].replace('_', ' ')} to itself")
        if kinds & {"near", "relative", "stack"} and not areas:
            raise _refuse(text, "relates one block to nothing: a second block is missing")
        unwanted = [a for a in r.areas if negated[a.start]]
        sources = [a for a in r.areas if a.source and not negated[a.start]]
        area = _one_area(text, tokens, areas, unwanted, sources)
        return BoardGoal("block_to_area", block=names[0], area=area)
    block, other = names
    for name, kind in relations.items():
        if kind in ("near", "separate", "relative", "stack") and name == block:
            block, other = other, block  # the block after "next to / from" is the reference
            break
    kind_of_other = relations.get(other)
    if kind_of_other == "relative":
        raise _refuse(
            text,
            f"places a block relative to the {other.replace('_', ' ')} (left of / above / "
            "behind …), which is no task of the board: say 'next to' (touching) instead",
        )
    if kind_of_other == "stack":
        raise _refuse(text, "asks to stack blocks, which is no task of the board")
    if areas:
        said = ", ".join(a.text for a in areas)
        raise _refuse(text, f"names two blocks and area(s) ({said}); one goal at a time, please")
    if separate_word or kind_of_other == "separate":
        return BoardGoal("separate", block=block, other=other)
    if kind_of_other == "near" or pos_words & TOGETHER_WORDS:
        return BoardGoal("block_to_block", block=block, other=other)
    raise _refuse(
        text,
        "names two blocks but not how they relate: say 'next to' (touching) or 'away from'",
    )


def _one_area(
    text: str,
    tokens: list[str],
    areas: list[Mention],
    negated_areas: list[Mention],
    sources: Sequence[Mention] = (),
) -> str:
    """The single target area of a block-to-area instruction, or a refusal naming why not."""
    bad = [a for a in areas if a.value is None]
    if bad:
        raise _refuse(text, f"names no area of the board: {bad[0].problem}")
    values = list(dict.fromkeys(a.value for a in areas if a.value is not None))
    if len(values) > 1:
        said = ", ".join(a.text for a in areas)
        raise _refuse(text, f"names more than one area ({said}); one goal at a time, please")
    if not values:
        direction = next((w for w in tokens if w in DIRECTIONS), None)
        if direction is not None:
            raise _refuse(
                text, f"names a block but no area of the board ({direction!r} is a direction)"
            )
        if negated_areas:
            said = ", ".join(a.text for a in negated_areas)
            raise _refuse(
                text, f"names a block but no area of the board (only where not to go: {said})"
            )
        if sources:
            said = ", ".join(a.text for a in sources)
            raise _refuse(
                text, f"names a block but no area of the board (only where it starts: {said})"
            )
        raise _refuse(text, "names a block but no area of the board")
    return values[0]
