"""Reading a language instruction into a task: one parser for every world that takes language.

A world declares a `Vocabulary`: the `Thing`s it can name (nouns and their synonyms, adjectives),
its task `Family`s (the verbs that do a task and their synonyms, the things a task needs and
those it may name besides, the prepositions it takes), and its filler words. `parse(text,
vocabulary)` returns the one task the instruction asks for, or raises `InstructionError` (a
`ValueError`) whose one line starts with ``instruction '<text>'`` and says why:

- a word the vocabulary does not have: the message names it, and what the world reads;
- a negation ("don't …", "never …"): a task is one thing to do;
- a rule of the world (`Vocabulary.rules`) that refuses with its own reason, or a word the world
  knows but no task takes (`Vocabulary.known`: "yellow" where no button is yellow);
- more than one task matched: the message lists them (ambiguous, or two tasks at once);
- no task matched: the message says what the nearest task still needs.

How an instruction is read. Case and punctuation are ignored; "n't" reads "not", a possessive
"'s" is dropped and hyphens split words; a word the vocabulary lacks is tried without -s, -es,
-ed or -ing ("pressed" reads "press", "wiping" reads "wipe"). Then, with word order free:

1. noun phrases of several words ("tea towel", "water bottle");
2. verbs, longest phrase first ("pick up" before "pick"); a phrase's later words may follow
   within `PARTICLE_GAP` words ("switch the lamp on", "pick the towel up"). A word that is both
   a verb and a noun ("switch", "light", "slide") is a noun after an article, an adjective or
   another noun ("the lamp's switch", "the light"), else a verb ("switch the lamp on");
3. the other words: nouns, adjectives (an adjective that describes one thing only names it, "tap
   red") and prepositions.

A family matches when the instruction names every thing and property it needs (and one of its
`Family.needs` words when it has some), names no other thing than those it may name, says no
verb that is not one of its verbs, no preposition it does not take, and after a preposition
only a thing that preposition may take in this task (`Family.roles`: what goes "into" goes into
the bowl). Word order is otherwise free: roles are read from prepositions, not from positions.
"""

from vlmpc.language.parser import PARTICLE_GAP, check_words, parse, read, tokens, unknown_words
from vlmpc.language.vocabulary import (
    ARTICLES,
    FILLERS,
    NEGATIONS,
    Family,
    InstructionError,
    Reading,
    Rule,
    Thing,
    Vocabulary,
    phrases,
)

__all__ = [
    "ARTICLES",
    "FILLERS",
    "NEGATIONS",
    "PARTICLE_GAP",
    "Family",
    "InstructionError",
    "Reading",
    "Rule",
    "Thing",
    "Vocabulary",
    "check_words",
    "parse",
    "phrases",
    "read",
    "tokens",
    "unknown_words",
]
