"""Reading a language instruction into a task: one parser for every world that takes language.

A world declares a `Vocabulary`: the `Thing`s it can name (nouns and their synonyms, adjectives),
its task `Family`s (the verbs that do a task and their synonyms, the things a task needs and
those it may name besides, the prepositions it takes), and its filler words. `parse(text,
vocabulary)` returns the one task the instruction asks for, or raises `InstructionError` (a
`ValueError`) whose one line starts with ``instruction '<text>'`` and says why:

- a word the vocabulary does not have: the message names it, and what the world reads;
- a negation ("don't …", "never …"): a task is one thing to do;
- a rule of the world (`Vocabulary.rules`) that refuses with its own reason;
- more than one task matched: the message lists them (ambiguous, or two tasks at once);
- no task matched: the message says what the nearest task still needs.

How an instruction is read. Case and punctuation are ignored; "n't" reads "not", a possessive
"'s" is dropped and hyphens split words; a word the vocabulary lacks is tried without -s, -es,
-ed or -ing ("pressed" reads "press", "wiping" reads "wipe"). Then, with word order free:

1. noun phrases of several words ("tea towel", "water bottle");
2. verb phrases, longest first; a phrase's later words may follow within a few words ("switch the
   lamp on", "pick the towel up");
3. single words: nouns, adjectives (an adjective that describes one thing only names it, "tap
   red"), prepositions and verbs. A word that is both a verb and a noun ("switch", "light",
   "slide") is a noun after an article, an adjective or another noun ("the lamp's switch",
   "the light"), else a verb ("switch the lamp on").

A family matches when the instruction names every thing and property it needs (and one of its
`Family.needs` words when it has some), names no other thing than those it may name, says no
verb that is not one of its verbs, and no preposition it does not take.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field

__all__ = [
    "ARTICLES",
    "FILLERS",
    "NEGATIONS",
    "PARTICLE_GAP",
    "Family",
    "InstructionError",
    "Reading",
    "Thing",
    "Vocabulary",
    "check_words",
    "parse",
    "phrases",
    "read",
    "tokens",
    "unknown_words",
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
PARTICLE_GAP = 4  # the most words between a verb and a later word of its phrase ("switch … on")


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
    """

    task: str
    verbs: tuple[str, ...]
    things: tuple[str, ...]
    properties: tuple[str, ...] = ()
    extras: tuple[str, ...] = ()
    prepositions: tuple[str, ...] | None = None
    needs: tuple[str, ...] = ()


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
    """

    text: str
    tokens: tuple[str, ...]
    verbs: frozenset[str]
    things: frozenset[str]
    nouns: frozenset[str]
    properties: frozenset[str]
    prepositions: frozenset[str]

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
            unknown = [t for t in (*f.things, *f.extras) if t not in names]
            if unknown:
                raise ValueError(f"Vocabulary {self.world}: {f.task} names no thing {unknown}")
            said = {p for t in self.things if t.name in f.things for p in t.adjectives}
            missing = [p for p in f.properties if p not in said]
            if missing:
                raise ValueError(
                    f"Vocabulary {self.world}: {f.task} needs properties {missing} that "
                    "none of its things has"
                )

    @property
    def vocabulary(self) -> frozenset[str]:
        """Every word this vocabulary knows."""
        phrases: list[str] = [*self.prepositions, *self.fillers, *self.known, *self.negations]
        for t in self.things:
            phrases += t.nouns
            phrases += [w for said in t.adjectives.values() for w in said]
        for f in self.families:
            phrases += [*f.verbs, *f.needs]
        words = {w for p in phrases for w in p.split()}
        return frozenset(words) | FILLERS | NEGATIONS

    def thing(self, name: str) -> Thing:
        return next(t for t in self.things if t.name == name)


def tokens(text: str, known: Iterable[str] = ()) -> list[str]:
    """Lower-case words of ``text``; a word not in ``known`` is tried without an ending."""
    t = text.lower().replace("\u2019", "'")
    t = re.sub(r"\bcan't\b", "can not", t)
    t = re.sub(r"\bwon't\b", "will not", t)
    t = re.sub(r"n't\b", " not", t)
    t = re.sub(r"'s\b", "", t).replace("'", "")
    words = re.sub(r"[^a-z0-9]+", " ", t).split()
    vocabulary = frozenset(known)
    return [_stem(w, vocabulary) if vocabulary else w for w in words]


def _stem(word: str, known: frozenset[str]) -> str:
    """``word``, or the known word it inflects (-s, -es, -ies, -ed, -ing, doubled consonant)."""
    if word in known:
        return word
    candidates: list[str] = []
    for ending in ("ing", "ed"):
        if word.endswith(ending) and len(word) >= len(ending) + 2:
            base = word[: -len(ending)]
            candidates += [base, base + "e"]
            if len(base) > 2 and base[-1] == base[-2]:
                candidates.append(base[:-1])  # "dropped", "dropping"
    if word.endswith("ies"):
        candidates.append(word[:-3] + "y")
    if word.endswith("es"):
        candidates.append(word[:-2])
    if word.endswith("s"):
        candidates.append(word[:-1])
    return next((c for c in candidates if c in known), word)


def read(text: str, vocabulary: Vocabulary) -> Reading:
    """The verbs, things, properties and prepositions ``text`` says (see the module docstring)."""
    toks = tokens(text, vocabulary.vocabulary)
    claimed = [False] * len(toks)
    nouns: dict[str, str] = {}  # noun phrase -> thing
    adjectives: dict[str, list[tuple[str, str]]] = {}  # word -> (thing, property)
    for t in vocabulary.things:
        nouns.update({n: t.name for n in t.nouns})
        for prop, said in t.adjectives.items():
            for w in said:
                adjectives.setdefault(w, []).append((t.name, prop))
    verbs = {v for f in vocabulary.families for v in f.verbs}
    noun_words = {n for n in nouns if " " not in n}
    things: set[str] = set()
    named: set[str] = set()
    said_verbs: set[str] = set()

    def noun_context(i: int) -> bool:
        before = toks[i - 1] if i > 0 else ""
        return before in ARTICLES or before in adjectives or before in noun_words

    # 1. noun phrases of several words, longest first
    for phrase in sorted((n for n in nouns if " " in n), key=lambda p: (-len(p.split()), p)):
        words = phrase.split()
        for i in range(len(toks) - len(words) + 1):
            if toks[i : i + len(words)] == words and not any(claimed[i : i + len(words)]):
                claimed[i : i + len(words)] = [True] * len(words)
                things.add(nouns[phrase])
                named.add(nouns[phrase])
    # 2. verb phrases, longest first; a later word may follow within PARTICLE_GAP words
    for phrase in sorted(verbs, key=lambda p: (-len(p.split()), p)):
        head, *rest = phrase.split()
        for i, w in enumerate(toks):
            if w != head or claimed[i] or (head in noun_words and noun_context(i)):
                continue
            at = _particles(toks, claimed, i, rest)
            if at is not None:
                for k in (i, *at):
                    claimed[k] = True
                said_verbs.add(phrase)
    # 3. single words
    said_properties: set[str] = set()
    said_prepositions: set[str] = set()
    for i, w in enumerate(toks):
        if claimed[i]:
            continue
        if w in noun_words:
            things.add(nouns[w])
            named.add(nouns[w])
        if w in adjectives:
            said_properties.update(prop for _, prop in adjectives[w])
            described = {thing for thing, _ in adjectives[w]}
            if len(described) == 1:
                things.update(described)
        if w in vocabulary.prepositions:
            said_prepositions.add(w)
    return Reading(
        text=text,
        tokens=tuple(toks),
        verbs=frozenset(said_verbs),
        things=frozenset(things),
        nouns=frozenset(named),
        properties=frozenset(said_properties),
        prepositions=frozenset(said_prepositions),
    )


def _particles(toks: list[str], claimed: list[bool], i: int, rest: list[str]) -> list[int] | None:
    """Where the later words ``rest`` of a verb phrase starting at token i are, if they are."""
    at: list[int] = []
    k = i
    for word in rest:
        found = next(
            (
                j
                for j in range(k + 1, min(k + 2 + PARTICLE_GAP, len(toks)))
                if toks[j] == word and not claimed[j]
            ),
            None,
        )
        if found is None:
            return None
        at.append(found)
        k = found
    return at


def parse(text: str, vocabulary: Vocabulary) -> str:
    """The task ``text`` asks for.

    Args:
        text: the instruction, in any case, punctuation and word order.
        vocabulary: the world's words.

    Returns:
        The `Family.task` of the one family that matches.

    Raises:
        InstructionError: one line saying which word was not understood, which tasks matched,
            or what the nearest task still needs (see the module docstring).
    """
    v = vocabulary
    reads = f"it reads {v.summary}"
    reading = read(text, v)
    if not reading.tokens:
        raise InstructionError(text, f"names no {v.world} task ({reads})")
    unknown = unknown_words(text, v)
    if unknown:
        said = ", ".join(map(repr, unknown))
        if not (reading.verbs or reading.things or reading.properties):
            raise InstructionError(
                text, f"names no {v.world} task (did not understand {said}; {reads})"
            )
        raise InstructionError(text, f"did not understand {said} ({reads})")
    negation = next((w for w in reading.tokens if w in NEGATIONS or w in v.negations), None)
    if negation is not None:
        raise InstructionError(
            text,
            f"says what not to do ({negation!r}); a {v.world} task is one thing to do: say it",
        )
    for rule in v.rules:
        why = rule(reading)
        if why is not None:
            raise InstructionError(text, why)
    named = [f for f in v.families if not _missing(f, reading)]
    fits = [f for f in named if _misfit(f, reading) is None]
    if len(fits) == 1:
        untaken = [w for w in reading.tokens if w in v.known]
        if untaken:
            raise InstructionError(
                text, f"says {untaken[0]!r}, which no {v.world} task takes ({reads})"
            )
        return fits[0].task
    several = fits if len(fits) > 1 else named
    if len(several) > 1:
        tasks = ", ".join(f.task for f in several)
        raise InstructionError(
            text,
            f"asks for {len(several)} tasks at once or is ambiguous: it matches {tasks}; say one",
        )
    if named:
        raise InstructionError(text, f"reads as {named[0].task}, but {_misfit(named[0], reading)}")
    if not (reading.verbs or reading.things):
        raise InstructionError(text, f"names no {v.world} task: no object, no action ({reads})")
    # the nearest family: the fewest things missing, then the fewest verbs it does not take
    nearest = min(
        v.families, key=lambda f: (len(_missing(f, reading)), len(reading.verbs - set(f.verbs)))
    )
    needs = " and ".join(_missing(nearest, reading))
    raise InstructionError(
        text, f"names no {v.world} task: {nearest.task} would need {needs} ({reads})"
    )


def unknown_words(text: str, vocabulary: Vocabulary) -> list[str]:
    """The words of ``text`` that ``vocabulary`` does not know (an inflection of a known word
    is known), each once, in order."""
    known = vocabulary.vocabulary
    return list(dict.fromkeys(w for w in tokens(text, known) if w not in known))


def check_words(text: str, vocabulary: Vocabulary) -> None:
    """Refuses ``text`` if it says a word ``vocabulary`` does not know (for a world that reads
    its tasks' details itself, after the shared check of its words).

    Raises:
        InstructionError: one line naming the words and what the world reads.
    """
    unknown = unknown_words(text, vocabulary)
    if unknown:
        said = ", ".join(map(repr, unknown))
        raise InstructionError(text, f"did not understand {said} (it reads {vocabulary.summary})")


def _missing(family: Family, reading: Reading) -> list[str]:
    """What ``family`` needs that ``reading`` does not say, each in words."""
    gaps = [f"the {t}" for t in family.things if t not in reading.things]
    gaps += [repr(p) for p in family.properties if p not in reading.properties]
    if family.needs and not reading.words & set(family.needs):
        gaps.append("one of " + "/".join(family.needs))
    return gaps


def _misfit(family: Family, reading: Reading) -> str | None:
    """Why ``family`` does not take what ``reading`` says besides what it needs, or None."""
    extra = sorted(reading.things - set(family.things) - set(family.extras))
    if extra:
        return f"{family.task} does not act on the {' and the '.join(extra)}"
    verbs = sorted(reading.verbs - set(family.verbs))
    if verbs:
        return f"{family.task} is not done by {' or '.join(map(repr, verbs))}"
    if family.prepositions is not None:
        bad = sorted(reading.prepositions - set(family.prepositions))
        if bad:
            return f"{family.task} takes no {' or '.join(map(repr, bad))}"
    return None
