"""Reading an instruction with a world's `Vocabulary` into its task (the rules are told in the
docstring of `vlmpc.language`)."""

from __future__ import annotations

import re
from collections.abc import Iterable

from vlmpc.language.vocabulary import (
    ARTICLES,
    NEGATIONS,
    Family,
    InstructionError,
    Reading,
    Vocabulary,
)

__all__ = ["PARTICLE_GAP", "check_words", "parse", "read", "tokens", "unknown_words"]

PARTICLE_GAP = 4  # the most words between a verb and a later word of its phrase ("switch … on")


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
    thing_at: dict[int, str] = {}  # token index -> the thing its noun names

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
                thing_at.update({k: nouns[phrase] for k in range(i, i + len(words))})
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
            thing_at[i] = nouns[w]
        if w in adjectives:
            said_properties.update(prop for _, prop in adjectives[w])
            described = {thing for thing, _ in adjectives[w]}
            if len(described) == 1:
                things.update(described)
        if w in vocabulary.prepositions:
            said_prepositions.add(w)
    objects: set[tuple[str, str]] = set()
    for i, w in enumerate(toks):
        if claimed[i] or w not in said_prepositions:
            continue
        j = i + 1
        while j < len(toks) and (toks[j] in ARTICLES or toks[j] in adjectives):
            j += 1
        if j in thing_at:
            objects.add((w, thing_at[j]))
    return Reading(
        text=text,
        tokens=tuple(toks),
        verbs=frozenset(said_verbs),
        things=frozenset(things),
        nouns=frozenset(named),
        properties=frozenset(said_properties),
        prepositions=frozenset(said_prepositions),
        objects=frozenset(objects),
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
    # of several families named and none fitting, one that takes every thing and verb said
    # only misreads a preposition ("wipe the towel with the water"): say that
    whole = [f for f in named if not _foreign(f, reading)]
    if not fits and len(whole) == 1:
        named = whole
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


def _foreign(family: Family, reading: Reading) -> bool:
    """Whether ``reading`` names a thing or says a verb that ``family`` does not take."""
    extra = reading.things - set(family.things) - set(family.extras)
    return bool(extra or reading.verbs - set(family.verbs))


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
    for preposition, thing in sorted(reading.objects):
        taken = family.roles.get(preposition)
        if taken is not None and thing not in taken:
            return (
                f"{family.task} takes {preposition!r} the {' or the '.join(taken)}, not the {thing}"
            )
    return None
