"""`vlmpc.values.parse_value`: the one converter of option values, text or file value alike."""

from __future__ import annotations

import sys
from typing import Literal

import pytest

from vlmpc.values import parse_value


@pytest.mark.parametrize(
    ("hint", "raw", "expected"),
    [
        (int, "3", 3),
        (int, 3.0, 3),
        (float, "0.25", 0.25),
        (float, 2, 2.0),
        (bool, "yes", True),
        (bool, False, False),
        (str, "none", "none"),  # text stays text, even the word "none"
        (str | None, "none", "none"),
        (int | None, "none", None),
        (float | None, None, None),
        (tuple[float, ...], "0.3,0.3", (0.3, 0.3)),
        (tuple[float, ...], [1, "2"], (1.0, 2.0)),
        (tuple[float, float, float], "0.1, 0.15, 0.4", (0.1, 0.15, 0.4)),
        (tuple[tuple[float, ...], tuple[float, ...]] | None, "[[1, 2], [3, 4]]", ((1, 2), (3, 4))),
        (Literal["ncc", "opencv"], "opencv", "opencv"),
    ],
)
def test_values_of_each_form_are_typed(hint: object, raw: object, expected: object) -> None:
    value = parse_value(hint, raw, "--x")
    assert value == expected and type(value) is type(expected)


@pytest.mark.parametrize(
    ("hint", "raw", "message"),
    [
        (int, "3.5", r"^--x '3\.5': expected int$"),
        (int, 3.5, r"^--x 3\.5: expected int$"),
        (int, True, r"^--x True: expected int$"),
        (float, "fast", r"^--x 'fast': expected float$"),
        (bool, "maybe", r"^--x 'maybe': expected bool \(true or false\)$"),
        (str, 3, r"^--x 3: expected str \(text\)$"),
        (tuple[float, float, float], "1,2", r"^--x '1,2': expected tuple\[float, float, float\]"),
        (Literal["ncc", "opencv"], "csrt", r"^--x 'csrt': expected .*one of 'ncc', 'opencv'"),
    ],
)
def test_a_value_of_the_wrong_form_is_one_line_naming_the_option(
    hint: object, raw: object, message: str
) -> None:
    with pytest.raises(ValueError, match=message) as err:
        parse_value(hint, raw, "--x")
    assert len(str(err.value).splitlines()) == 1


def test_planner_overrides_need_no_pydantic(monkeypatch: pytest.MonkeyPatch) -> None:
    from vlmpc.config import PlannerConfig, apply_overrides

    monkeypatch.setitem(sys.modules, "pydantic", None)  # an import of it would fail
    config = apply_overrides(PlannerConfig(), {"sampling.sigma": "0.3,0.2", "mppi_gamma": 1})
    assert config.sampling.sigma == (0.3, 0.2) and config.mppi_gamma == 1.0
    with pytest.raises(ValueError, match=r"^--planner\.sampling\.w_vlm '-1': .*finite and >= 0"):
        apply_overrides(PlannerConfig(), {"sampling.w_vlm": "-1"})
