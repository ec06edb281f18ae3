"""The words a world's instructions use: things, task families, fillers (`vlmpc.language`).

A world declares one `Vocabulary`; `vlmpc.language.parser` reads instructions with it. Word
lists are written with `phrases` ("pick up, lift, grab").
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property

__all__ = [
    "ARTICLES",
    "FILLERS",
    "NEGATIONS",
    "Family",
    "InstructionError",
    "Reading",
    "Rule",
    "Thing",
    "Vocabulary",
    "phrases",
]


def phrases(text: str) -> tuple[str, ...]:
    """The comma-separated phrases of ``text``: ``phrases("pick up, lift")`` is
    ``("pick up", "lift")`` (how vocabularies write their word lists)."""
    return tuple(p.strip() for p in text.split(",") if p.strip())


# Words every world reads as filler: articles, politeness, pronouns, conjunctions.
ARTICLES = frozenset(phrases("the, a, an, this, that, these, those, its, their, my, your, our"))
FILLERS = ARTICLES | frozenset(
    phrases(
        "please, kindly, can, could, would, will, you, i, we, me, us, want, need, like, it, "
        "them, one, then, and, now, just, is, are, be, do, so, go, ahead, try"
    )
)
NEGATIONS = frozenset(("not", "never"))


class InstructionError(ValueError):
    """An instruction that names no single task; the message is one line saying why."""

    def __init__(self, text: str, why: str) -> None:
        super().__init__(f"instruction {text!r} {why}")


@dataclass(frozen=True)
class Thing:
    """An object a world's instructions can name.

    Attributes:
        name: its name in families and messages ("bowl").
        nouns: the words or phrases that name it, synonyms included ("bowl", "dish").
        adjectives: property name -> the words that say it ({"upright": ("upright", "standing")}).
    """

    name: str
    nouns: tuple[str, ...]
    adjectives: Mapping[str, tuple[str, ...]] = field(default_factory=dict)


@dataclass(frozen=True)
class Family:
    """A task and the words that ask for it.

    Attributes:
        task: the task's name.
        verbs: the verbs (phrases too: "turn on", "pick up") that do it, synonyms included.
        things: the names of the things it needs named.
        properties: the adjective properties it needs said ("red" of the button).
        extras: the things it may name besides (a tool, an obstacle, the table).
        prepositions: the prepositions it takes; None: any the vocabulary has.
        needs: words of which it needs one said ("off", "floor": where a block goes); none: no
            such need.
        roles: preposition -> the things it may take: ``{"into": ("bowl",)}`` says that what
            goes "into" something goes into the bowl ("put the bowl into the banana" is
            refused); a preposition not listed takes any thing.
    """

    task: str
    verbs: tuple[str, ...]
    things: tuple[str, ...]
    properties: tuple[str, ...] = ()
    extras: tuple[str, ...] = ()
    prepositions: tuple[str, ...] | None = None
    needs: tuple[str, ...] = ()
    roles: Mapping[str, tuple[str, ...]] = field(default_factory=dict)


@dataclass(frozen=True)
class Reading:
    """What an instruction says, in the vocabulary's terms.

    Attributes:
        text: the instruction as given.
        tokens: its normalised words, in order.
        verbs: the verb phrases said, as declared ("turn on").
        things: the things named (by a noun, or by an adjective that describes one thing only).
        nouns: the things named by a noun.
        properties: the adjective properties said ("red").
        prepositions: the prepositions said (those not taken by a verb phrase).
        objects: (preposition, thing) for each thing said right after a preposition (articles
            and adjectives between them skipped): ("into", "bowl").
    """

    text: str
    tokens: tuple[str, ...]
    verbs: frozenset[str]
    things: frozenset[str]
    nouns: frozenset[str]
    properties: frozenset[str]
    prepositions: frozenset[str]
    objects: frozenset[tuple[str, str]] = frozenset()

    @property
    def words(self) -> frozenset[str]:
        return frozenset(self.tokens)


Rule = Callable[[Reading], str | None]


@dataclass(frozen=True)
class Vocabulary:
    """The words of one world's instructions.

    Attributes:
        world: how messages name the world ("RoboDesk").
        things: what its instructions can name.
        families: one per task.
        summary: what it reads, one line ("grasp the towel, turn on the lamp"): refusals end with
            it.
        prepositions: the prepositions it knows.
        fillers: words it reads as filler besides `FILLERS`.
        known: words it knows that no task takes, for its rules to refuse with a reason
            ("close", "yellow"); said and not refused by a rule, they refuse the instruction.
        negations: words that negate besides `NEGATIONS`.
        rules: the world's own refusals, run on the reading before matching: each returns why
            it refuses, or None.
    """

    world: str
    things: tuple[Thing, ...]
    families: tuple[Family, ...]
    summary: str
    prepositions: tuple[str, ...] = ()
    fillers: tuple[str, ...] = ()
    known: tuple[str, ...] = ()
    negations: tuple[str, ...] = ()
    rules: tuple[Rule, ...] = ()

    def __post_init__(self) -> None:
        names = [t.name for t in self.things]
        tasks = [f.task for f in self.families]
        for what, listed in (("thing", names), ("task", tasks)):
            twice = sorted({n for n in listed if listed.count(n) > 1})
            if twice:
                raise ValueError(f"Vocabulary {self.world}: {what} names {twice} are not unique")
        for f in self.families:
            roles = [t for taken in f.roles.values() for t in taken]
            unknown = [t for t in (*f.things, *f.extras, *roles) if t not in names]
            if unknown:
                raise ValueError(f"Vocabulary {self.world}: {f.task} names no thing {unknown}")
            said = {p for t in self.things if t.name in f.things for p in t.adjectives}
            missing = [p for p in f.properties if p not in said]
            if missing:
                raise ValueError(
                    f"Vocabulary {self.world}: {f.task} needs properties {missing} that "
                    "none of its things has"
                )

    @cached_property
    def vocabulary(self) -> frozenset[str]:
        """Every word this vocabulary knows."""
        said: list[str] = [*self.prepositions, *self.fillers, *self.known, *self.negations]
        for t in self.things:
            said += t.nouns
            said += [w for words in t.adjectives.values() for w in words]
        for f in self.families:
            said += [*f.verbs, *f.needs]
        words = {w for p in said for w in p.split()}
        return frozenset(words) | FILLERS | NEGATIONS
