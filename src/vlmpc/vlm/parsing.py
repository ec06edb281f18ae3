"""Model replies → typed answers: JSON extraction, box formats, strict validation.

Every parser takes the raw reply text and raises `ParseError` (a ValueError) with a message
saying what was wrong; it never guesses. Accepted shapes:

- JSON: a bare object, one inside a Markdown fence (```json ... ```), or the first object/array
  embedded in prose.
- Boxes, given a `BoxFrame`: a list of 4 numbers, two pairs ``[[x1, y1], [x2, y2]]``, a dict with
  ``bbox_2d`` / ``bbox`` / ``box``, or a string with 4 numbers such as Qwen's ``(x1,y1),(x2,y2)``
  (also inside ``<box>...</box>``). ``frame.kind`` says what the numbers mean: ``"norm1000"``
  (Qwen-VL, Qwen2-VL, Qwen3-VL: 0–1000 of the image) or ``"pixel"`` (pixels of the image that
  was sent, e.g. Qwen2.5-VL on its client-side resized image, or GPT-4o). The result is in pixels
  of the observation, clipped to it; inverted or empty boxes are rejected.
- Signs: -1, 0, +1 as numbers or strings ("+1", "-1", "0"); anything else (2, 0.5, "up", true)
  is rejected.
- w_D: 0, 0.5 or 1 as a number or string.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from typing import Any, Literal

from vlmpc.types import Box
from vlmpc.vlm.base import CostWeight, DirectionProposal, Localization

__all__ = [
    "BoxFrame",
    "ParseError",
    "extract_json",
    "parse_box",
    "parse_direction",
    "parse_grounding",
    "parse_localization",
    "parse_objects",
    "parse_qwen_refs",
    "parse_sign",
    "parse_weight",
]

BoxKind = Literal["pixel", "norm1000"]


class ParseError(ValueError):
    """A reply that does not match the answer schema."""


@dataclass(frozen=True)
class BoxFrame:
    """How to read box numbers from a model.

    Attributes:
        kind: "pixel" (pixels of the sent image) or "norm1000" (0–1000 of the image).
        sent_size: (width, height) of the image sent to the model.
        obs_size: (width, height) of the observation the boxes must be expressed in.
    """

    kind: BoxKind
    sent_size: tuple[int, int]
    obs_size: tuple[int, int]

    def __post_init__(self) -> None:
        if self.kind not in ("pixel", "norm1000"):
            raise ValueError(f"BoxFrame.kind must be 'pixel' or 'norm1000', got {self.kind!r}")
        if min(*self.sent_size, *self.obs_size) <= 0:
            raise ValueError(
                f"BoxFrame sizes must be positive, got {self.sent_size}, {self.obs_size}"
            )

    def scale(self) -> tuple[float, float]:
        """Factors (sx, sy) from reply numbers to observation pixels."""
        ow, oh = self.obs_size
        if self.kind == "norm1000":
            return ow / 1000.0, oh / 1000.0
        sw, sh = self.sent_size
        return ow / sw, oh / sh


_FENCE = re.compile(r"```[a-zA-Z0-9_-]*\s*(.*?)```", re.DOTALL)
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_QWEN_REF = re.compile(
    r"(?:<ref>|<\|object_ref_start\|>)(.*?)(?:</ref>|<\|object_ref_end\|>)\s*"
    r"(?:<box>|<\|box_start\|>)(.*?)(?:</box>|<\|box_end\|>)",
    re.DOTALL,
)


def extract_json(text: str) -> Any:
    """The JSON value in a reply: bare, fenced, or the first object/array inside prose."""
    if not isinstance(text, str):
        raise ParseError(f"reply must be text, got {type(text).__name__}")
    stripped = text.strip()
    candidates = [stripped, *(m.strip() for m in _FENCE.findall(text))]
    for cand in candidates:
        try:
            return json.loads(cand)
        except ValueError:
            pass
    decoder = json.JSONDecoder()
    for i, ch in enumerate(text):
        if ch in "{[":
            try:
                value, _ = decoder.raw_decode(text, i)
            except ValueError:
                continue
            if isinstance(value, dict | list):
                return value
    raise ParseError(f"no JSON found in reply {_short(text)}")


def parse_sign(value: Any, axis: str = "axis") -> int:
    """One direction sign in {-1, 0, +1}; rejects everything else."""
    if isinstance(value, bool):
        raise ParseError(f"sign for {axis!r} must be -1, 0 or +1, got boolean {value}")
    if isinstance(value, int | float):
        if math.isfinite(value) and value in (-1, 0, 1):
            return int(value)
    elif isinstance(value, str):
        s = value.strip()
        if s in ("-1", "0", "+0", "-0", "1", "+1"):
            return int(s)
    raise ParseError(f"sign for {axis!r} must be -1, 0 or +1, got {value!r}")


def _flag(value: Any, name: str, words: dict[str, int]) -> int:
    if isinstance(value, bool):
        return int(value)
    if isinstance(value, int | float) and value in (0, 1):
        return int(value)
    if isinstance(value, str) and value.strip().lower() in words:
        return words[value.strip().lower()]
    raise ParseError(f"{name} must be one of 0, 1 or {sorted(words)}, got {value!r}")


_GRIPPER_WORDS = {"0": 0, "1": 1, "open": 0, "opened": 0, "close": 1, "closed": 1}
_BOOL_WORDS = {"true": 1, "false": 0, "yes": 1, "no": 0, "0": 0, "1": 1}


def _as_object(text_or_obj: Any) -> dict[str, Any]:
    obj = extract_json(text_or_obj) if isinstance(text_or_obj, str) else text_or_obj
    if not isinstance(obj, dict):
        raise ParseError(f"reply must be a JSON object, got {type(obj).__name__}")
    return obj


def parse_direction(reply: Any, axes: tuple[str, ...], has_gripper: bool) -> DirectionProposal:
    """φ_s reply → DirectionProposal. Every axis in ``axes`` is required."""
    obj = _as_object(reply)
    signs_obj = obj.get("signs", obj)
    if not isinstance(signs_obj, dict):
        raise ParseError(f"'signs' must be an object of axis -> sign, got {signs_obj!r}")
    missing = [a for a in axes if a not in signs_obj]
    if missing:
        raise ParseError(f"signs missing for axes {missing}; expected {list(axes)}")
    signs = {a: parse_sign(signs_obj[a], a) for a in axes}
    gripper: int | None = None
    if has_gripper:
        if "gripper" not in obj:
            raise ParseError("'gripper' (0 open, 1 closed) is required")
        gripper = _flag(obj["gripper"], "gripper", _GRIPPER_WORDS)
    target = obj.get("target", "")
    if not isinstance(target, str):
        raise ParseError(f"'target' must be a string, got {target!r}")
    done = bool(_flag(obj.get("done", False), "done", _BOOL_WORDS))
    return DirectionProposal(signs=signs, gripper=gripper, target=target.strip(), done=done)


def _numbers(value: Any) -> list[float]:
    if isinstance(value, str):
        return [float(m) for m in _NUMBER.findall(value)]
    if isinstance(value, bool):
        raise ParseError(f"box coordinates must be numbers, got {value!r}")
    if isinstance(value, int | float):
        return [float(value)]
    if isinstance(value, list | tuple):
        out: list[float] = []
        for v in value:
            out.extend(_numbers(v))
        return out
    raise ParseError(f"box coordinates must be numbers, got {value!r}")


def parse_box(value: Any, frame: BoxFrame) -> Box | None:
    """One box → Box in observation pixels, clipped; None when the model says not visible."""
    if value is None or (isinstance(value, str) and value.strip().lower() in ("", "null", "none")):
        return None
    if isinstance(value, dict):
        for key in ("bbox_2d", "bbox", "box"):
            if key in value:
                return parse_box(value[key], frame)
        raise ParseError(f"box object needs 'bbox_2d', 'bbox' or 'box', got keys {sorted(value)}")
    nums = _numbers(value)
    if len(nums) != 4 or not all(math.isfinite(v) for v in nums):
        raise ParseError(f"a box needs 4 finite numbers x1, y1, x2, y2, got {value!r}")
    x1, y1, x2, y2 = nums
    if x2 < x1 or y2 < y1:
        raise ParseError(f"box must have x1 <= x2 and y1 <= y2, got {nums}")
    sx, sy = frame.scale()
    box = Box(x1 * sx, y1 * sy, x2 * sx, y2 * sy).clip(*frame.obs_size)
    if box.width <= 0 or box.height <= 0:
        raise ParseError(f"box {nums} is empty inside the {frame.obs_size} observation")
    return box


def _named(entry: Any, frame: BoxFrame, what: str) -> tuple[str, Box | None]:
    if isinstance(entry, dict) and ("box" in entry or "bbox_2d" in entry or "bbox" in entry):
        name = entry.get("name", entry.get("label", ""))
        if not isinstance(name, str):
            raise ParseError(f"{what} name must be a string, got {name!r}")
        return name.strip(), parse_box(entry, frame)
    return "", parse_box(entry, frame)


def parse_localization(reply: Any, frame: BoxFrame) -> Localization:
    """φ_C reply → Localization with boxes in observation pixels."""
    obj = _as_object(reply)
    for key in ("end_effector", "subgoal"):
        if key not in obj:
            raise ParseError(f"'{key}' is required in a localization reply")
    ee = parse_box(obj["end_effector"], frame)
    sub_name, sub_box = _named(obj["subgoal"], frame, "subgoal")
    raw = obj.get("interference", [])
    if raw is None:
        raw = []
    if not isinstance(raw, list):
        raise ParseError(f"'interference' must be a list, got {raw!r}")
    names: list[str] = []
    boxes: list[Box] = []
    for entry in raw:
        name, box = _named(entry, frame, "interference")
        if box is not None:
            names.append(name)
            boxes.append(box)
    return Localization(
        end_effector=ee,
        subgoal=sub_box,
        interference=tuple(boxes),
        subgoal_name=sub_name,
        interference_names=tuple(names),
    )


def parse_weight(reply: Any) -> CostWeight:
    """φ_D reply → CostWeight; accepts {"w_pixel": x}, a bare number, or a numeric string."""
    value: Any
    if isinstance(reply, str):
        s = reply.strip()
        value = float(s) if _NUMBER.fullmatch(s) else extract_json(s)
    else:
        value = reply
    if isinstance(value, dict):
        for key in ("w_pixel", "w_D", "w_d", "weight"):
            if key in value:
                value = value[key]
                break
        else:
            raise ParseError(f"weight reply needs 'w_pixel', got keys {sorted(value)}")
    if isinstance(value, str) and _NUMBER.fullmatch(value.strip()):
        value = float(value.strip())
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParseError(f"w_pixel must be 0, 0.5 or 1, got {value!r}")
    for allowed in (0.0, 0.5, 1.0):
        if value == allowed:
            return CostWeight(w_pixel=allowed)
    raise ParseError(f"w_pixel must be 0, 0.5 or 1, got {value!r}")


def parse_objects(reply: Any) -> tuple[str, tuple[str, ...]]:
    """Reasoning stage: (sub-goal name, interference names)."""
    obj = _as_object(reply)
    sub = obj.get("subgoal")
    if not isinstance(sub, str) or not sub.strip():
        raise ParseError(f"'subgoal' must be a non-empty string, got {sub!r}")
    raw = obj.get("interference", [])
    if not isinstance(raw, list) or not all(isinstance(n, str) for n in raw):
        raise ParseError(f"'interference' must be a list of names, got {raw!r}")
    return sub.strip(), tuple(n.strip() for n in raw if n.strip())


def parse_qwen_refs(text: str) -> list[tuple[str, str]]:
    """(name, box text) pairs from Qwen ``<ref>name</ref><box>(x1,y1),(x2,y2)</box>`` markup."""
    return [(name.strip(), box) for name, box in _QWEN_REF.findall(text)]


def parse_grounding(reply: str, names: tuple[str, ...], frame: BoxFrame) -> dict[str, Box | None]:
    """Grounding stage: a box (or None) for each requested name, matched case-insensitively.

    Accepts {"boxes": [{"name", "box"}]}, a list of {"label"/"name", "bbox_2d"} (Qwen2.5-VL),
    or Qwen ``<ref>`` markup. Names the model did not return map to None.
    """
    found: dict[str, Box | None] = {}
    refs = parse_qwen_refs(reply)
    if refs:
        for name, box_text in refs:
            found[name.lower()] = parse_box(box_text, frame)
    else:
        value = extract_json(reply)
        entries = value.get("boxes") if isinstance(value, dict) else value
        if not isinstance(entries, list):
            raise ParseError(f"grounding reply needs a list of boxes, got {_short(reply)}")
        for entry in entries:
            if not isinstance(entry, dict):
                raise ParseError(f"each grounding entry must be an object, got {entry!r}")
            name, box = _named(entry, frame, "grounding")
            found[name.lower()] = box
    return {n: found.get(n.strip().lower()) for n in names}


def _short(text: str, limit: int = 120) -> str:
    text = str(text)
    return repr(text if len(text) <= limit else text[:limit] + "...")
