"""`MujocoEnv`: what the envs of the MuJoCo worlds share, the observation of a rendered simulator.

An env subclasses it, calls ``super().__init__(image_size)`` and provides ``render()`` (the
observation frame, uint8 (S, S, 3) with S = ``image_size``), ``privileged()`` (its simulator
knowledge for the oracle), ``get_state()`` and ``close()``. It gets:

- `observe`: the frame (black while ``render_enabled`` is False: solvers and checks that need
  no pixels skip the render), the state, the step count and the privileged information, with
  the seconds the render and the privileged information took in ``last_step_timing``; and
  where the env shows a VLM a larger frame (``vlm_image_size``, its `render_vlm`), that frame
  as ``Observation.vlm_image``;
- `observe_after`: the same at the end of a control step, with the physics' seconds too;
- use as a context manager (``with Env(...) as env:`` closes it).

`Renderers` holds an env's MuJoCo renderers, one per frame size and kind, made on first use: the
RGB frames and the segmentation (geom id per pixel) its boxes come from.
"""

from __future__ import annotations

import time
from typing import Any, Self

import mujoco as mj
import numpy as np

from vlmpc.types import Observation, Privileged

__all__ = ["MujocoEnv", "Renderers", "flex_geom_id"]


def flex_geom_id(model: mj.MjModel, flex: Any) -> Any:
    """The pseudo geom id of flex ``flex`` (an id or an array of ids): ``model.ngeom + flex``,
    so that contacts and segmentation pixels of a flex (a cloth) read like a geom's."""
    return model.ngeom + flex


class Renderers:
    """The renderers of one MuJoCo model, one per (height, width, segmentation), made on first
    use (a renderer holds a GL context: making one a frame would cost more than the frame)."""

    def __init__(self, model: mj.MjModel) -> None:
        self.model = model
        self._made: dict[tuple[int, int, bool], mj.Renderer] = {}

    def _get(self, height: int, width: int, segmentation: bool) -> mj.Renderer:
        key = (height, width, segmentation)
        if key not in self._made:
            r = mj.Renderer(self.model, height, width)
            if segmentation:
                r.enable_segmentation_rendering()
            self._made[key] = r
        return self._made[key]

    def rgb(self, data: mj.MjData, camera: str, height: int, width: int) -> np.ndarray:
        """uint8 (height, width, 3): ``camera``'s frame of ``data``."""
        r = self._get(height, width, False)
        r.update_scene(data, camera)
        return r.render().copy()

    def geom_ids(self, data: mj.MjData, camera: str, height: int, width: int) -> np.ndarray:
        """(height, width) geom id of every pixel of ``camera``'s frame, −1 where none is seen;
        a flex's pixels have its pseudo geom id (`flex_geom_id`)."""
        r = self._get(height, width, True)
        r.update_scene(data, camera)
        seg = r.render()
        kind = seg[..., 1]
        flex = np.where(
            kind == int(mj.mjtObj.mjOBJ_FLEX), flex_geom_id(self.model, seg[..., 0]), -1
        )
        return np.where(kind == int(mj.mjtObj.mjOBJ_GEOM), seg[..., 0], flex)

    def close(self) -> None:
        for r in self._made.values():
            r.close()
        self._made = {}


class MujocoEnv:
    """Base of a simulated env that renders its observations (module docstring).

    Args:
        image_size: side of the square observation in pixels.

    Attributes:
        image_size: as above.
        steps: control steps since the last reset (the subclass counts them).
        render_enabled: False: black frames.
        last_step_timing: seconds of the last step's "physics", "render" and "privileged".
        vlm_image_size: side of the frame a VLM is shown, or None (the observation itself);
            set by an env that renders one (`render_vlm`).
    """

    def __init__(self, image_size: int) -> None:
        self.image_size = image_size
        self.steps = 0
        self.render_enabled = True
        self.last_step_timing: dict[str, float] = {}
        self.vlm_image_size: int | None = None

    def render(self) -> np.ndarray:
        """The observation frame, uint8 (S, S, 3)."""
        raise NotImplementedError

    def render_vlm(self) -> np.ndarray | None:
        """The frame a VLM is shown, uint8 (V, V, 3) with V = ``vlm_image_size``; None where
        the env shows the observation itself (the default)."""
        return None

    def privileged(self) -> dict[str, Any]:
        """The simulator's knowledge of the current state (the world's keys)."""
        raise NotImplementedError

    def get_state(self) -> np.ndarray:
        """The full simulator state as a flat float64 vector."""
        raise NotImplementedError

    def close(self) -> None:
        """Releases the renderers."""

    def observe(self) -> Observation:
        """The current observation (module docstring)."""
        t0 = time.perf_counter()
        vlm_image = None
        if self.render_enabled:
            image = self.render()
            vlm_image = self.render_vlm()
        else:
            image = np.zeros((self.image_size, self.image_size, 3), dtype=np.uint8)
        t1 = time.perf_counter()
        priv = self.privileged()
        t2 = time.perf_counter()
        self.last_step_timing.update(render=t1 - t0, privileged=t2 - t1)
        return Observation(
            image=image,
            state=self.get_state(),
            step=self.steps,
            privileged=Privileged.from_mapping(priv),
            vlm_image=vlm_image,
        )

    def observe_after(self, physics_started: float) -> Observation:
        """The observation at the end of a control step whose physics began at
        ``physics_started`` (a `time.perf_counter` reading) and has just ended."""
        physics = time.perf_counter() - physics_started
        obs = self.observe()
        self.last_step_timing["physics"] = physics
        return obs

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
