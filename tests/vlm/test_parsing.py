"""Parsers: recorded-style replies and hypothesis properties."""

from __future__ import annotations

import contextlib
import json

import pytest
from hypothesis import given
from hypothesis import strategies as st

from vlmpc.types import Box
from vlmpc.vlm.parsing import (
    BoxFrame,
    ParseError,
    extract_json,
    parse_box,
    parse_direction,
    parse_grounding,
    parse_localization,
    parse_sign,
    parse_weight,
)

AXES = ("dx", "dy", "dz", "wrist")
OBS64 = BoxFrame("norm1000", sent_size=(448, 448), obs_size=(64, 64))
PIX = BoxFrame("pixel", sent_size=(448, 336), obs_size=(64, 48))

json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.text(max_size=10),
    lambda kids: (
        st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=6), kids, max_size=4)
    ),
    max_leaves=12,
)


@given(
    st.dictionaries(st.text(max_size=8), json_values, max_size=5),
    st.sampled_from(["bare", "fence", "prose"]),
)
def test_extract_json_roundtrips(obj: dict, wrap: str) -> None:
    text = json.dumps(obj)
    if wrap == "fence":
        text = f"Here it is:\n```json\n{text}\n```\nThanks"
    elif wrap == "prose":
        text = f"My answer is {text} as requested."
    assert extract_json(text) == obj


@given(st.text(max_size=200))
def test_parsers_raise_only_parse_errors(text: str) -> None:
    for parse in (
        lambda t: parse_direction(t, AXES, True),
        lambda t: parse_localization(t, OBS64),
        parse_weight,
        lambda t: parse_grounding(t, ("a",), OBS64),
    ):
        with contextlib.suppress(ParseError):
            parse(text)


@given(st.sampled_from([-1, 0, 1, -1.0, 0.0, 1.0, "-1", "0", "+1", "1", " +1 "]))
def test_valid_signs(value: object) -> None:
    assert parse_sign(value) in (-1, 0, 1)


@given(
    st.one_of(
        st.integers().filter(lambda v: v not in (-1, 0, 1)),
        st.floats().filter(lambda v: v not in (-1.0, 0.0, 1.0)),
        st.booleans(),
        st.text(max_size=5).filter(lambda s: s.strip() not in ("-1", "0", "+0", "-0", "1", "+1")),
        st.none(),
    )
)
def test_malformed_signs_rejected(value: object) -> None:
    with pytest.raises(ParseError):
        parse_sign(value)


@given(st.lists(st.sampled_from([-1, 0, 1]), min_size=4, max_size=4), st.sampled_from([0, 1]))
def test_direction_roundtrip(signs: list[int], gripper: int) -> None:
    reply = json.dumps(
        {"target": "x", "signs": dict(zip(AXES, signs, strict=True)), "gripper": gripper}
    )
    d = parse_direction(reply, AXES, has_gripper=True)
    assert d.signs == dict(zip(AXES, signs, strict=True)) and d.gripper == gripper and not d.done


def test_direction_rejects_missing_axis_and_gripper() -> None:
    with pytest.raises(ParseError, match="wrist"):
        parse_direction('{"signs": {"dx": 1, "dy": 0, "dz": 0}, "gripper": 0}', AXES, True)
    with pytest.raises(ParseError, match="gripper"):
        parse_direction('{"signs": {"dx": 1, "dy": 0, "dz": 0, "wrist": 0}}', AXES, True)
    d = parse_direction(
        '{"signs": {"dx": "+1", "dy": 0, "dz": 0, "wrist": 0}, "done": "true"}', AXES, False
    )
    assert d.gripper is None and d.done and d.signs["dx"] == 1


coord = st.floats(min_value=0, max_value=1000, allow_nan=False)


@given(coord, coord, coord, coord, st.sampled_from(["list", "pairs", "qwen", "dict"]))
def test_norm1000_boxes_scale_into_the_observation(
    a: float, b: float, c: float, d: float, form: str
) -> None:
    x1, x2 = sorted((a, c))
    y1, y2 = sorted((b, d))
    value: object = {
        "list": [x1, y1, x2, y2],
        "pairs": [[x1, y1], [x2, y2]],
        "qwen": f"<box>({x1},{y1}),({x2},{y2})</box>",
        "dict": {"bbox_2d": [x1, y1, x2, y2]},
    }[form]
    if x2 * 0.064 <= x1 * 0.064 or y2 * 0.064 <= y1 * 0.064:
        with pytest.raises(ParseError):
            parse_box(value, OBS64)
        return
    box = parse_box(value, OBS64)
    assert isinstance(box, Box)
    expected = [x1 * 0.064, y1 * 0.064, x2 * 0.064, y2 * 0.064]
    assert box.as_array() == pytest.approx(expected, rel=1e-6, abs=1e-6)


@given(st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), min_size=0, max_size=6))
def test_any_numbers_give_a_valid_box_or_parse_error(nums: list[float]) -> None:
    try:
        box = parse_box(nums, PIX)
    except ParseError:
        return
    assert box is not None
    assert 0 <= box.x1 < box.x2 <= 64 and 0 <= box.y1 < box.y2 <= 48


def test_pixel_boxes_map_from_the_sent_image_and_clip() -> None:
    box = parse_box([-70, 0, 224, 700], PIX)  # sent 448×336 -> obs 64×48
    assert box == Box(0.0, 0.0, 32.0, 48.0)
    with pytest.raises(ParseError, match="x1 <= x2"):
        parse_box([10, 0, 5, 5], PIX)
    assert parse_box(None, PIX) is None and parse_box("null", PIX) is None


def test_localization_and_grounding_forms() -> None:
    loc = parse_localization(
        '{"end_effector": null, "subgoal": [0, 0, 500, 500], '
        '"interference": [{"name": "cup", "box": "(0,0),(1000,1000)"},'
        ' {"name": "gone", "box": null}]}',
        OBS64,
    )
    assert loc.end_effector is None and loc.subgoal == Box(0, 0, 32, 32)
    assert loc.interference_names == ("cup",)
    qwen = (
        "<ref>red button</ref><box>(0,0),(500,500)</box> and "
        "<ref>gripper</ref><box>(500,500),(1000,1000)</box>"
    )
    found = parse_grounding(qwen, ("Red Button", "gripper", "ball"), OBS64)
    assert found == {"Red Button": Box(0, 0, 32, 32), "gripper": Box(32, 32, 64, 64), "ball": None}
    qwen25 = '```json\n[{"bbox_2d": [0, 0, 224, 168], "label": "cup"}]\n```'
    assert parse_grounding(qwen25, ("cup",), PIX) == {"cup": Box(0, 0, 32, 24)}


@given(st.one_of(st.floats(allow_nan=True), st.integers(), st.text(max_size=6)))
def test_weight_only_accepts_three_values(value: object) -> None:
    try:
        w = parse_weight(json.dumps({"w_pixel": value}))
    except ParseError:
        assert value not in (0, 0.5, 1) or isinstance(value, str)
        return
    assert w.w_pixel in (0.0, 0.5, 1.0)
    number = value.strip() if isinstance(value, str) else value  # the parser strips text
    assert float(number) in (0.0, 0.5, 1.0)  # type: ignore[arg-type]


def test_weight_forms() -> None:
    assert parse_weight("0.5").w_pixel == 0.5
    assert parse_weight('{"w_pixel": "1"}').w_pixel == 1.0
    with pytest.raises(ParseError):
        parse_weight('{"w_pixel": 0.7}')
    with pytest.raises(ParseError):
        parse_weight('{"w_pixel": true}')
