"""A vocabulary is checked when it is built; word lists are written with `phrases`."""

from __future__ import annotations

import pytest

from vlmpc.language import Family, Thing, Vocabulary, phrases


def test_phrases_split_at_commas():
    assert phrases("pick up, lift ,, grab") == ("pick up", "lift", "grab")


def test_every_word_of_a_vocabulary_is_known():
    pan = Thing("pan", nouns=("frying pan",), adjectives={"hot": ("hot", "very warm")})
    v = Vocabulary("k", (pan,), (Family("a", ("pick up",), ("pan",)),), summary="", fillers=("x",))
    assert {"frying", "pan", "hot", "very", "warm", "pick", "up", "x", "the", "not"} <= v.vocabulary


def test_a_vocabulary_is_checked_when_built():
    pan = Thing("pan", nouns=("pan",))
    with pytest.raises(ValueError, match="thing names \\['pan'\\] are not unique"):
        Vocabulary("k", things=(pan, pan), families=(), summary="")
    with pytest.raises(ValueError, match="task names \\['a'\\] are not unique"):
        Vocabulary("k", (pan,), (Family("a", ("put",), ("pan",)),) * 2, summary="")
    with pytest.raises(ValueError, match="a names no thing \\['lid'\\]"):
        Vocabulary("k", (pan,), (Family("a", ("put",), ("lid",)),), summary="")
    with pytest.raises(ValueError, match="a names no thing \\['lid'\\]"):
        Vocabulary("k", (pan,), (Family("a", ("put",), ("pan",), roles={"in": ("lid",)}),), "")
    with pytest.raises(ValueError, match="needs properties \\['hot'\\]"):
        Vocabulary("k", (pan,), (Family("a", ("put",), ("pan",), ("hot",)),), summary="")
