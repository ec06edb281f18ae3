"""The `World` base class: what a world tells the framework, as class attributes and methods.

A world is a package under `vlmpc.worlds` (or a plugin) whose ``__init__`` subclasses `World`,
sets its attributes and overrides the methods it supports, then calls
``vlmpc.worlds.register(MyWorld())``. Only `build` is required; every other method raises
`Unsupported` until a world overrides it, and `World.supports` tells which ones a world has
(the commands ask before they use one, and say so in one line when a world lacks it).

The methods take keyword arguments (``make_env(task=..., image_size=...)``). World modules must
import cheaply (no physics, no torch at module level): building the CLI's ``--help`` loads them
all, so an override imports its env inside the method.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Protocol

import numpy as np

from vlmpc.types import ActionSpace, Box, Observation, Task

if TYPE_CHECKING:
    from vlmpc.config import PlannerConfig, TrackerConfig
    from vlmpc.worlds.env import Env, Simulator

__all__ = [
    "GOAL_KINDS",
    "CollectPolicy",
    "GoalFileWorld",
    "GoalSet",
    "RecordedStates",
    "Unsupported",
    "World",
    "WorldBuild",
    "WorldRequest",
]

GOAL_KINDS = ("image", "language")
_CHECKOUT = Path(__file__).resolve().parents[3]  # src/vlmpc/worlds/base.py -> the project root


class Unsupported(NotImplementedError):
    """A world was asked for something it does not provide (see `World.supports`)."""


@dataclass(frozen=True)
class WorldRequest:
    """What an entry point asks a world to build for one episode.

    Attributes:
        task: one of the world's tasks.
        instance: task instance j (a row of a goal file, or a reset seed).
        goals_dir: directory of the world's goal files, or None for the world's default.
        oracle: the VLM is the privileged oracle: attach its boxes to every observation.
        quality: render quality preset (worlds without presets ignore it).
        instruction: a fixed language instruction instead of the instance's own, or None.
        image_size: observation side in pixels, or None for the world's (or predictor's) size.
        predictor: "dmvfn" or "simulator" (a world may then pick its observation size).
        predictor_size: the DMVFN-Act checkpoint's frame size when known, else None.
        table_rgb, light_scale: the episode's look (`vlmpc.appearance.Look`); worlds without
            ``World.appearance`` only ever get the default (None, 1.0).
        arm_model: an MJCF file of the world's robot arm to use in place of its own, or None;
            worlds without ``World.arm_models`` only ever get None.
        arm_joints: the arm model's joint names (the world's default naming when None).
        arm_site: the arm model's tool site (the world's default naming when None).
        vlm_image_size: side of the frame a VLM is shown (`vlmpc.types.Observation.vlm_image`,
            a second render of the same camera), or None: the observation itself; worlds
            without ``World.vlm_views`` only ever get None.
    """

    task: str
    instance: int = 0
    goals_dir: str | None = None
    oracle: bool = True
    quality: str = "fast"
    instruction: str | None = None
    image_size: int | None = None
    predictor: str = "dmvfn"
    predictor_size: int | None = None
    table_rgb: tuple[float, float, float] | None = None
    light_scale: float = 1.0
    arm_model: str | None = None
    arm_joints: tuple[str, ...] | None = None
    arm_site: str | None = None
    vlm_image_size: int | None = None


@dataclass
class WorldBuild:
    """One episode's world, as `World.build` returns it.

    Attributes:
        env: the env, not yet reset to ``start``.
        task: the full task (goal image and/or instruction; the entry point drops what the goal
            kind does not use).
        start: the state ``run_episode`` resets to.
        predictor: a predictor of the world's own that replaces DMVFN-Act and the simulator
            (the toy world's exact one), or None.
        vlm: a VLM of the world's own that replaces the oracle (the toy's), or None.
        details: what the record must state besides the generic fields (e.g. the instruction).
        goal_state: the instance's goal state when the world stores one (its goal image can
            then be re-rendered in another look, `World.render_state`), else None.
        goal_look: the look the goal image was rendered in (`vlmpc.appearance.Look`; None =
            the default look).
    """

    env: Env
    task: Task
    start: np.ndarray
    predictor: Any = None
    vlm: Any = None
    details: dict[str, Any] = field(default_factory=dict)
    goal_state: np.ndarray | None = None
    goal_look: Any = None


@dataclass(frozen=True)
class CollectPolicy:
    """A data-collection policy for one episode: its name and the action it takes."""

    name: str
    act: Callable[[Observation], np.ndarray]


class GoalSet(Protocol):
    """A task's goal instances as a world's goal file holds them (`World.load_goals`)."""

    start_states: np.ndarray  # (n, S) the state each instance starts from
    goal_states: np.ndarray  # (n, S) the state its demonstration reached
    goal_images: np.ndarray  # (n, H, W, 3) uint8, the goal state's observation
    solve_steps: np.ndarray  # (n,) the steps each instance's demonstration took

    def __len__(self) -> int: ...


class RecordedStates(Protocol):
    """A view of a world that shows recorded states (`World.recorded_states`): the effector's
    box in each (`vlmpc.data.effector`), without stepping any physics."""

    image_size: int

    def restore(self, state: np.ndarray) -> None:
        """Puts a recorded state (S,) into the view."""
        ...

    def effector_box(self, source: str) -> Box | None:
        """The effector's box in the restored state, by "segmentation" or "projection"."""
        ...

    def coverage(self, entity: str) -> np.ndarray:
        """(H, W) float32: 1 where ``entity`` shows in the restored state's frame."""
        ...

    def close(self) -> None: ...


class World:
    """A world: its name, tasks, defaults, and how to build an episode of it.

    Class attributes (override in the subclass):
        name: the world's name (``--env``, ``--suite``, the ``world`` of stores and records).
        summary: one line for ``--help``.
        action_space: its named, bounded actions.
        tasks: its task names, in a fixed order (a task's index seeds the planner's generator).
        instructions: the default language instruction L of each task.
        goals: the goal kinds its tasks have, among ("image", "language").
        default_task, default_goal, default_preset, max_steps: defaults of an episode
            (``max_steps`` counts env steps with the zero-action step; ``default_task`` None =
            the first task).
        default_vlm: the `vlmpc.vlm.make_vlm` spec used when ``--vlm`` is not given: a world
            with a synthetic VLM sight table (`vlmpc.vlm.synthetic_sight`) names its calibrated
            preset ("synthetic:gpt4o"), one without it the privileged "oracle".
        presets: the planner presets that suit its action units.
        planner_presets: presets of its own, by name (e.g. for actions in metres), next to
            `vlmpc.config.preset`'s.
        image_size: its default observation side in pixels.
        goals_dir: the default directory of its goal files, or None (instances are seeds).
        checkpoint: the shipped DMVFN-Act checkpoint directory for it, or None.
        tracker: its tracker config (e.g. an action Jacobian), or None for the default.
        oracle: the privileged oracle's table {task: Guide | TaskKnowledge}
            (`vlmpc.vlm.knowledge`), or None when the oracle cannot drive it.
        axis_hints: how each action axis moves things in its camera image, for VLM prompts.
        privileged_predictor: the label of ``WorldBuild.predictor`` when the world has one.
        render_quality: its env takes render quality presets (``--quality``).
        quality_presets: their names, the reference first (`vlmpc bench env`).
        appearance: its build honours ``WorldRequest.table_rgb`` and ``light_scale`` (others
            refuse a look other than the default).
        arm_models: its build puts ``WorldRequest.arm_model`` (a user's MJCF of its arm) in
            place of its own arm (others refuse the option).
        vlm_views: its env renders ``WorldRequest.vlm_image_size`` frames for the VLM, and
            the synthetic VLM's boxes from their segmentation (others refuse the option).
        state_dim: the recorded state's length when fixed (checked), else None.
        goal_demo_steps: the default demonstration length of `generate_goals`.
        is_default: ``--env`` / ``--suite`` mean this world when not given
            (`vlmpc.worlds.default_world`).
    """

    name: ClassVar[str]
    summary: ClassVar[str]
    action_space: ClassVar[ActionSpace]
    tasks: ClassVar[tuple[str, ...]]
    instructions: ClassVar[Mapping[str, str]]
    goals: ClassVar[tuple[str, ...]] = GOAL_KINDS
    default_task: ClassVar[str | None] = None
    default_goal: ClassVar[str] = "image"
    presets: ClassVar[tuple[str, ...]] = ("cpu", "paper")
    default_preset: ClassVar[str] = "cpu"
    default_vlm: ClassVar[str] = "oracle"
    planner_presets: ClassVar[Mapping[str, PlannerConfig]] = {}
    max_steps: ClassVar[int] = 15
    image_size: ClassVar[int] = 64
    goals_dir: ClassVar[str | None] = None
    checkpoint: ClassVar[Path | None] = None
    tracker: ClassVar[TrackerConfig | None] = None
    oracle: ClassVar[Mapping[str, Any] | None] = None
    axis_hints: ClassVar[Mapping[str, str] | None] = None
    privileged_predictor: ClassVar[str | None] = None
    render_quality: ClassVar[bool] = False
    quality_presets: ClassVar[tuple[str, ...]] = ()
    appearance: ClassVar[bool] = False
    arm_models: ClassVar[bool] = False
    vlm_views: ClassVar[bool] = False
    state_dim: ClassVar[int | None] = None
    goal_demo_steps: ClassVar[int] = 15
    is_default: ClassVar[bool] = False

    # ---- an episode ---------------------------------------------------------------------

    def build(self, request: WorldRequest) -> WorldBuild:
        """The env, task and start state of one episode (the one method a world must have)."""
        raise Unsupported(f"the {self.name} world does not build episodes")

    def validate(self, request: WorldRequest) -> None:
        """Checks a request before anything is built (config errors fail early)."""
        del request

    def task_for_instruction(self, instruction: str) -> str:
        """The task a free instruction asks for; a ValueError saying what was not understood
        (a world that takes language reads it with `vlmpc.language` and its own vocabulary)."""
        raise Unsupported(f"the {self.name} world reads no instructions")

    # ---- simulation ---------------------------------------------------------------------

    def copy(self, live: Any) -> Simulator:
        """A second env of the same world, task and looks as ``live``, for the simulator
        predictor (perfect predictions)."""
        raise Unsupported(f"the {self.name} world has no simulator copy: use --predictor dmvfn")

    def render_state(self, *, env: Any, state: np.ndarray) -> np.ndarray:
        """The observation image (H, W, 3) uint8 of a stored state in ``env``'s look (goal
        images re-rendered in another look); the episode resets ``env`` afterwards."""
        raise Unsupported(f"the {self.name} world cannot re-render a stored state")

    # ---- data ---------------------------------------------------------------------------

    def make_env(self, *, task: str, image_size: int, quality: str = "fast") -> Simulator:
        """An env of ``task`` at ``image_size`` for collection and benchmarks."""
        raise Unsupported(f"the {self.name} world cannot collect data")

    def collect_policy(
        self, *, task: str, scripted: bool, rng: np.random.Generator
    ) -> CollectPolicy:
        """The policy of one collected episode (called after the env is reset)."""
        raise Unsupported(f"the {self.name} world cannot collect data")

    def policy_mixes(self) -> Mapping[str, Callable[..., CollectPolicy]]:
        """Named collection mixes besides the standard one (`vlmpc collect --policies NAME`):
        ``mix(task, scripted, rng) -> CollectPolicy``; none by default."""
        return {}

    def scripted_policy(
        self, *, task: str, noise: float = 0.0, rng: np.random.Generator | None = None
    ) -> Callable[[Observation], np.ndarray]:
        """The task's scripted solver with action noise of std ``noise`` (drawn from ``rng``):
        observation -> action. It reads privileged observations (`vlmpc episode`,
        `vlmpc bench env|tracking`); call it after the env is reset."""
        raise Unsupported(f"the {self.name} world has no scripted solver")

    def recorded_states(self, *, image_size: int) -> RecordedStates:
        """A view that restores recorded states and boxes the effector in them."""
        raise Unsupported(
            f"effector boxes need a world that can restore its states; this one is {self.name!r}"
        )

    def project_effector(self, *, view: RecordedStates, states: np.ndarray) -> np.ndarray:
        """Fast "projection" boxes: recorded states (L+1, S) -> effector image points (L+1, 2)."""
        raise Unsupported(f"the {self.name} world has no effector projection")

    def event_states(self, *, states: np.ndarray) -> np.ndarray:
        """Recorded states (L+1, S) -> (L+1, R) bool: the state of each of the world's R
        discrete indicators (RoboDesk: its three lights lit) in each frame."""
        raise Unsupported(f"the {self.name} world has no events")

    def event_regions(self, *, image_size: int) -> np.ndarray:
        """(R, H, W) bool: the pixels where each indicator shows in the camera image (fixed
        camera and indicators: one mask each for every frame)."""
        raise Unsupported(f"the {self.name} world has no events")

    @property
    def has_events(self) -> bool:
        return self.supports("event_states") and self.supports("event_regions")

    def events(self, *, states: Sequence[np.ndarray], image_size: int) -> list[np.ndarray]:
        """Per episode (L+1, H, W) bool: in frame j the regions of every indicator whose state
        differs from frame j − 1 (none in frame 0), for training on rare events."""
        regions = self.event_regions(image_size=image_size)  # (R, H, W)
        out = []
        for s in states:
            lit = self.event_states(states=s)  # (L+1, R)
            toggled = lit[1:] != lit[:-1]  # (L, R)
            events = np.zeros((lit.shape[0], image_size, image_size), bool)
            events[1:] = (toggled[:, :, None, None] & regions[None]).any(axis=1)
            out.append(events)
        return out

    # ---- goal files ---------------------------------------------------------------------

    def generate_goals(
        self,
        *,
        task: str,
        count: int,
        seed: int,
        noise: float,
        max_tries: int,
        on_instance: Callable[[], object] | None = None,
        demo_steps: int | None = None,
        look: Any = None,
    ) -> tuple[GoalSet, int]:
        """``count`` goal instances of ``task`` from scripted demonstrations -> (the goal set,
        how many seeds failed)."""
        raise Unsupported(f"the {self.name} world has no goal files (its instances are seeds)")

    def save_goals(self, *, directory: str, goals: GoalSet) -> Path:
        """Writes a goal set to its file in ``directory``; returns the file."""
        raise Unsupported(f"the {self.name} world has no goal files (its instances are seeds)")

    def load_goals(self, *, directory: str, task: str) -> GoalSet:
        """The goal set of ``task`` in ``directory`` (errors name the file)."""
        raise Unsupported(f"the {self.name} world has no goal files (its instances are seeds)")

    def verify_goals(self, *, goals: GoalSet) -> list[int]:
        """The indices of instances that fail the world's check (its goal state's success test;
        a world may also re-run the instance's demonstration from its start state)."""
        raise Unsupported(f"the {self.name} world has no goal files (its instances are seeds)")

    # ---- what the framework asks of every world ------------------------------------------

    def supports(self, method: str) -> bool:
        """Whether this world overrides ``method`` (e.g. "copy", "make_env", "load_goals")."""
        base = getattr(World, method, None)
        if base is None or not callable(base):
            raise ValueError(f"World has no method {method!r}")
        return getattr(type(self), method) is not base

    @property
    def can_collect(self) -> bool:
        return self.supports("make_env") and self.supports("collect_policy")

    @property
    def first_task(self) -> str:
        """``default_task``, or the first task when the world names none."""
        return self.default_task or self.tasks[0]

    def goal_folder(self, directory: str | None = None) -> Path:
        """Where to read goal files: ``directory`` (default ``goals_dir``) as given when it exists
        from the working directory or is absolute, else the same relative path below the checkout
        that holds this package (so that a run from another directory finds the shipped goals).
        Records keep the path as given; only reading resolves it."""
        given = Path(directory or self.goals_dir or "")
        if given.is_absolute() or given.exists():
            return given
        shipped = _CHECKOUT / given
        return shipped if shipped.exists() else given

    def check_task(self, task: str, argument: str = "task") -> str:
        """``task`` if it is one of this world's, else a ValueError listing the valid ones."""
        if task not in self.tasks:
            raise ValueError(
                f"{argument} must be one of the {self.name} tasks {', '.join(self.tasks)}; "
                f"got {task!r}"
            )
        return task

    def task_index(self, task: str) -> int:
        return self.tasks.index(self.check_task(task))

    def check(self) -> None:
        """A ValueError naming the world and what is wrong with its attributes."""
        name = getattr(self, "name", "")
        if not name or not name.replace("_", "").isalnum():
            raise ValueError(f"World.name must be a word like 'ur5_table', got {name!r}")
        for attr in ("summary", "action_space", "tasks", "instructions"):
            if not hasattr(self, attr):
                raise ValueError(f"World {name}: set the class attribute {attr!r}")
        if not self.tasks or len(set(self.tasks)) != len(self.tasks):
            raise ValueError(f"World {name}: tasks must be distinct and non-empty")
        if self.first_task not in self.tasks:
            raise ValueError(
                f"World {name}: default_task {self.default_task!r} is not in {self.tasks}"
            )
        if not self.goals or any(g not in GOAL_KINDS for g in self.goals):
            raise ValueError(f"World {name}: goals must be among {GOAL_KINDS}")
        if self.default_goal not in self.goals:
            raise ValueError(f"World {name}: default_goal must be one of {self.goals}")
        if self.default_preset not in (*self.presets, *self.planner_presets):
            raise ValueError(f"World {name}: default_preset must be one of {self.presets}")
        missing = [t for t in self.tasks if t not in self.instructions]
        if missing:
            raise ValueError(f"World {name}: no instruction for tasks {missing}")
        if self.max_steps < 1 or not 8 <= self.image_size <= 1024:
            raise ValueError(f"World {name}: max_steps >= 1, image_size in [8, 1024]")
        if not self.supports("build"):
            raise ValueError(f"World {name}: override build(request)")


class GoalFileWorld(World):
    """A `World` whose goal files are written and read by one module of its own (``goals_module``,
    imported only when a goal method runs): it defines ``save_goals(directory, goals)``,
    ``load_goals(directory, task)`` and ``verify_goals(goals)``; the world still writes its own
    `generate_goals` (its demonstrations take world-specific options)."""

    goals_module: ClassVar[str]

    def _goals(self) -> Any:
        return importlib.import_module(self.goals_module)

    def save_goals(self, *, directory: str, goals: GoalSet) -> Path:
        written: Path = self._goals().save_goals(directory, goals)
        return written

    def load_goals(self, *, directory: str, task: str) -> GoalSet:
        loaded: GoalSet = self._goals().load_goals(directory, task)
        return loaded

    def verify_goals(self, *, goals: GoalSet) -> list[int]:
        return list(self._goals().verify_goals(goals))
