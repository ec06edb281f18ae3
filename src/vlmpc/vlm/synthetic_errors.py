"""The synthetic VLM's error model: one dataclass of rates, named presets, and the draws.

Every rate is a field of `ErrorRates`; a preset is a named `ErrorRates`. The draws take a
``numpy.random.Generator`` and consume a fixed number of numbers per call whatever the outcome,
so that the same seed and the same pixels give the same answers.

Presets and what they rest on (docs/synthetic-vlm.md has the table):

- ``perfect``: no error at all: the ceiling of what a VLM could say from the pixels and words.
- ``qwen25vl`` (a Qwen2.5-VL-7B-class model). Grounding: Qwen2.5-VL-7B localises 90.0 % of
  RefCOCO val referring expressions (box IoU >= 0.5) — Qwen2.5-VL Technical Report
  (arXiv:2502.13923, the grounding table; the same figure is quoted from its model card). We
  read the 10 % failures as half missed, half the wrong (look-alike) object:
  ``miss_rate`` = ``confusion_rate`` = 0.05. Centre jitter and scale error of the boxes that
  are right: 0.10 of the box size each (ASSUMPTION: IoU >= 0.5 allows far more; no published
  per-box spread was found). Spatial relations: ASSUMPTION, no per-relation accuracy of this
  model was found; sign flip 0.15, false stay 0.10, false move 0.10, 2x along the view axis;
  gripper 0.10; φ_D 0.15.
- ``gpt4o`` (a GPT-4o-class model). Grounding: no published RefCOCO accuracy of GPT-4o was
  found; hosted chat models without a grounding head are reported to give poor boxes, so the
  preset takes twice the Qwen rates (ASSUMPTION): miss 0.10, confusion 0.10, jitter 0.20,
  scale 0.20. Spatial relations: ASSUMPTION, no per-relation GPT-4o figure was found; BLINK
  (arXiv:2404.12390, abstract) reports GPT-4V at 51.26 % over its 14 perception tasks against
  95.70 % for humans, and SpatialMQA (arXiv:2505.19015, abstract) the best model at 48.14 %
  against 98.40 % — multiple-choice benchmarks whose errors include more than a left/right
  sign. Sign flip 0.10, false stay 0.05, false move 0.05, 2x along the view axis; gripper
  0.05; φ_D 0.05.

Each ASSUMPTION above is labelled as such in the preset's ``source``; replace it with a measured
figure when one is found, and cite it there.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from vlmpc.types import Box

__all__ = ["PRESETS", "RATE_FIELDS", "ErrorRates", "preset", "with_rates"]

W_CHOICES = (0.0, 0.5, 1.0)


def _rate(name: str, value: float) -> None:
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"ErrorRates.{name} must be a probability in [0, 1], got {value}")


@dataclass(frozen=True)
class ErrorRates:
    """How often and how badly the synthetic VLM errs (probabilities per answer).

    Attributes:
        center_jitter: s.d. of a box centre's shift, a fraction of the box's width/height (φ_C).
        scale_error: s.d. of the log of a box's width/height factor (φ_C).
        miss_rate: probability an entity that is visible is not found (φ_C, φ_s).
        confusion_rate: probability the box of a look-alike entity is returned instead (φ_C).
        sign_flip: probability an axis that should move answers the opposite sign (φ_s).
        false_stay: probability an axis that should move answers 0 (φ_s).
        false_move: probability an axis that should stay answers ±1 (φ_s).
        view_scale: the three sign rates are multiplied by this along the camera's view axis
            (>= 1; capped so that the rates still sum to at most 1).
        gripper_flip: probability the gripper answer is the other one (φ_s).
        weight_error: probability φ_D answers one of the two other weights (φ_D).
        source: where the rates come from (citations and ASSUMPTION labels).
    """

    center_jitter: float = 0.0
    scale_error: float = 0.0
    miss_rate: float = 0.0
    confusion_rate: float = 0.0
    sign_flip: float = 0.0
    false_stay: float = 0.0
    false_move: float = 0.0
    view_scale: float = 1.0
    gripper_flip: float = 0.0
    weight_error: float = 0.0
    source: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        if not self.center_jitter >= 0 or not self.scale_error >= 0:
            raise ValueError(
                "ErrorRates.center_jitter and scale_error must be >= 0 (fractions of a box), "
                f"got {self.center_jitter}, {self.scale_error}"
            )
        for name in (
            "miss_rate",
            "confusion_rate",
            "sign_flip",
            "false_stay",
            "false_move",
            "gripper_flip",
            "weight_error",
        ):
            _rate(name, getattr(self, name))
        if self.miss_rate + self.confusion_rate > 1.0:
            raise ValueError("ErrorRates.miss_rate + confusion_rate must be <= 1")
        if self.sign_flip + self.false_stay > 1.0:
            raise ValueError("ErrorRates.sign_flip + false_stay must be <= 1")
        if not self.view_scale >= 1.0:
            raise ValueError(f"ErrorRates.view_scale must be >= 1, got {self.view_scale}")

    def scaled(self, factor: float) -> ErrorRates:
        """Every rate (and spread) times ``factor``, probabilities capped to stay valid."""
        if not factor >= 0:
            raise ValueError(f"factor must be >= 0, got {factor}")

        def cap(v: float) -> float:
            return min(1.0, v * factor)

        miss, conf = cap(self.miss_rate), cap(self.confusion_rate)
        if miss + conf > 1.0:
            miss, conf = miss / (miss + conf), conf / (miss + conf)
        flip, stay = cap(self.sign_flip), cap(self.false_stay)
        if flip + stay > 1.0:
            flip, stay = flip / (flip + stay), stay / (flip + stay)
        return replace(
            self,
            center_jitter=self.center_jitter * factor,
            scale_error=self.scale_error * factor,
            miss_rate=miss,
            confusion_rate=conf,
            sign_flip=flip,
            false_stay=stay,
            false_move=cap(self.false_move),
            gripper_flip=cap(self.gripper_flip),
            weight_error=cap(self.weight_error),
            source=f"{self.source} (all rates x{factor:g})",
        )

    def as_dict(self) -> dict[str, float | str]:
        """The rates as a plain dict (for records and reports)."""
        return asdict(self)

    # ---- the draws (each consumes a fixed count of random numbers) -------------------------

    def perceive(
        self,
        name: str,
        box: Box | None,
        lookalikes: list[tuple[str, Box]],
        width: int,
        height: int,
        rng: np.random.Generator,
    ) -> Box | None:
        """φ_C's answer for one entity: missed, confused with a look-alike, or jittered.

        Args:
            name: the entity asked for (for the caller's logs only).
            box: its true visible box, or None when the camera does not show it.
            lookalikes: (name, box) of the visible look-alike entities, in a fixed order.
            width, height: the image size (boxes are clipped to it).
            rng: the episode's generator; 6 numbers are drawn whatever happens.
        """
        u, pick, jx, jy, sx, sy = rng.random(2).tolist() + rng.standard_normal(4).tolist()
        del name
        if box is None:
            return None
        if u < self.miss_rate:
            return None
        if u < self.miss_rate + self.confusion_rate and lookalikes:
            box = lookalikes[min(int(pick * len(lookalikes)), len(lookalikes) - 1)][1]
        if self.center_jitter == 0 and self.scale_error == 0:
            return box
        cx, cy = box.center
        w, h = max(box.width, 1.0), max(box.height, 1.0)
        cx += jx * self.center_jitter * w
        cy += jy * self.center_jitter * h
        w *= float(np.exp(sx * self.scale_error))
        h *= float(np.exp(sy * self.scale_error))
        out = Box(cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2).clip(width, height)
        return out if out.width > 0 and out.height > 0 else None

    def sign(self, truth: int, view: bool, rng: np.random.Generator) -> int:
        """φ_s's answer for one axis whose true sign is ``truth`` (-1, 0, +1); 2 draws."""
        u, s = rng.random(2).tolist()
        k = self.view_scale if view else 1.0
        if truth == 0:
            return (1 if s < 0.5 else -1) if u < min(1.0, self.false_move * k) else 0
        flip, stay = self.sign_flip * k, self.false_stay * k
        if flip + stay > 1.0:
            flip, stay = flip / (flip + stay), stay / (flip + stay)
        if u < flip:
            return -truth
        if u < flip + stay:
            return 0
        return truth

    def gripper(self, truth: int, rng: np.random.Generator) -> int:
        """φ_s's gripper answer (0 open / 1 closed); 1 draw."""
        return 1 - truth if rng.random() < self.gripper_flip else truth

    def weight(self, truth: float, rng: np.random.Generator) -> float:
        """φ_D's answer; 2 draws."""
        u, s = rng.random(2).tolist()
        if u >= self.weight_error:
            return truth
        others = [w for w in W_CHOICES if w != truth]
        return others[0] if s < 0.5 else others[1]


PRESETS: dict[str, ErrorRates] = {
    "perfect": ErrorRates(source="no errors: the ceiling of what pixels and words allow"),
    "qwen25vl": ErrorRates(
        center_jitter=0.10,
        scale_error=0.10,
        miss_rate=0.05,
        confusion_rate=0.05,
        sign_flip=0.15,
        false_stay=0.10,
        false_move=0.10,
        view_scale=2.0,
        gripper_flip=0.10,
        weight_error=0.15,
        source=(
            "miss+confusion 0.10 from Qwen2.5-VL-7B RefCOCO val 90.0 % (Qwen2.5-VL Technical "
            "Report, arXiv:2502.13923, grounding table); jitter, scale and every φ_s / φ_D "
            "rate: ASSUMPTION (no published figure found)"
        ),
    ),
    "gpt4o": ErrorRates(
        center_jitter=0.20,
        scale_error=0.20,
        miss_rate=0.10,
        confusion_rate=0.10,
        sign_flip=0.10,
        false_stay=0.05,
        false_move=0.05,
        view_scale=2.0,
        gripper_flip=0.05,
        weight_error=0.05,
        source=(
            "ASSUMPTION throughout (no per-relation or RefCOCO figure of GPT-4o found): "
            "grounding twice the qwen25vl rates; context: BLINK (arXiv:2404.12390) GPT-4V "
            "51.26 % vs humans 95.70 % over 14 perception tasks; SpatialMQA "
            "(arXiv:2505.19015) best model 48.14 % vs humans 98.40 %"
        ),
    ),
}


def preset(name: str) -> ErrorRates:
    """The preset ``name``; ``<name>x<k>`` scales it by k (e.g. "qwen25vlx2")."""
    key = name.strip().lower()
    if key in PRESETS:
        return PRESETS[key]
    base, sep, factor = key.rpartition("x")
    if sep and base in PRESETS:
        try:
            return PRESETS[base].scaled(float(factor))
        except ValueError:
            pass
    raise ValueError(
        f"unknown synthetic VLM preset {name!r}; presets: {', '.join(PRESETS)} "
        "(or PRESETxK, e.g. qwen25vlx2, to scale every rate by K)"
    )


RATE_FIELDS: tuple[str, ...] = tuple(f for f in ErrorRates.__dataclass_fields__ if f != "source")


def with_rates(rates: ErrorRates, overrides: Mapping[str, str]) -> ErrorRates:
    """``rates`` with some fields set from text (the spec's ``?center_jitter=0&...``), e.g. to
    see what one error costs. Unknown names and values out of range raise a ValueError naming
    the option."""
    if not overrides:
        return rates
    values: dict[str, float] = {}
    for name, text in overrides.items():
        if name not in RATE_FIELDS:
            raise ValueError(
                f"unknown synthetic VLM option {name!r}; options: seed, {', '.join(RATE_FIELDS)}"
            )
        try:
            values[name] = float(text)
        except ValueError:
            message = f"synthetic VLM option {name} must be a number, got {text!r}"
            raise ValueError(message) from None
    shown = ", ".join(f"{k} {v:g}" for k, v in sorted(values.items()))
    return replace(rates, **values, source=f"{rates.source} (set by the spec: {shown})")
