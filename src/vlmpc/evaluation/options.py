"""The options of a run and of one episode: the single declaration the CLI derives its flags from.

`RunOptions` holds what one run of the planner is, shared by a single episode and a benchmark of
many: `EpisodeConfig` (one episode) and `vlmpc.evaluation.runner.EvalConfig` (a grid of them)
both extend it, and the flags of `vlmpc run` and `vlmpc eval` are derived from its fields
(`vlmpc.commands.options`), so the two cannot drift. Fields left None take the world's defaults
(`vlmpc.worlds.World`): task, goal, preset, max_steps, goals_dir. ``planner`` holds dotted
overrides of the planner's config ("sampling.sigma", "cost.repulsion_radius",
"tracker.search_radius", "mppi_gamma", ...), checked against `vlmpc.config.PlannerConfig`.

Light on purpose (no torch): the CLI imports it to build ``--help``.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from vlmpc.config import METHODS, PlannerConfig, apply_overrides
from vlmpc.vlm.factory import reads_boxes
from vlmpc.worlds import World, default_world, get_world, world_names

__all__ = [
    "PIXEL_METHODS",
    "PREDICTORS",
    "EpisodeConfig",
    "RobotOptions",
    "RunOptions",
    "did_you_mean",
    "look_of",
    "options_of",
    "resolve_options",
    "run_appearance",
]

PIXEL_METHODS: tuple[str, ...] = ("vlmpc-pd", "vp2-mppi")
PREDICTORS: tuple[str, ...] = ("dmvfn", "simulator")


def did_you_mean(name: str, choices: Iterable[str]) -> str:
    """ " (did you mean 'x'?)" for the nearest of ``choices`` to a misspelt name, else ""."""
    close = difflib.get_close_matches(str(name), list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _opt(help_text: str, flag: str | None = None, **extra: Any) -> Any:
    """Field metadata the CLI derives its flags from."""
    return {"help": help_text, **({"flag": flag} if flag else {}), **extra}


@dataclass(frozen=True)
class RunOptions:
    """What one run of the planner is, shared by a single episode and a benchmark.

    Attributes:
        goal: "image" (the instance's goal image G) or "language" (the instruction L); None =
            the world's default.
        vlm: a `vlmpc.vlm.make_vlm` spec ("synthetic:gpt4o", "oracle", "openai:gpt-4o",
            "replay:DIR", ...); None = the world's default (`World.default_vlm`: the calibrated
            synthetic VLM where the world has one).
        predictor: "dmvfn" (DMVFN-Act) or "simulator" (the world itself: perfect, privileged).
        checkpoint: DMVFN-Act checkpoint directory; None = the world's shipped one; "untrained"
            = random weights (latency benchmarks only).
        preset: planner preset: "cpu", "paper", or one of the world's own; None = the world's.
        goals_dir: directory of the world's goal files; None = the world's default.
        max_steps: env steps including the zero-action step (VP²: 15); None = the world's.
        num_samples, horizon: override the preset's N and T (None keeps them).
        quality: render quality preset of worlds that have them.
        vlm_log: JSONL call log of network VLMs.
        device: torch device of the predictor ("auto", "cpu", "cuda", "cuda:k"); None = auto.
        instruction: a fixed instruction instead of the instance's (a world with a parser picks
            the task from it).
        image_size: observation side in pixels for worlds whose size may change.
        table_rgb: the table's colour, RGB in [0, 1] ("R,G,B" on the command line); None = the
            world's own (`vlmpc.appearance`; worlds without appearance options refuse others).
        light_scale: factor on the lights' strength, in [0, 3].
        appearance_suite: a look per instance ("tablecloth3": the paper's three tablecloths,
            changed every 10 instances); takes the place of ``table_rgb``.
        goal_look: "run" re-renders goal images in the episode's look from the stored goal
            states where the world can (else warns); "file" keeps the goal file's images (and
            warns when their look is not the episode's).
        arm_model: an MJCF file of the robot arm in place of the world's own (worlds with
            ``World.arm_models``; others refuse it), e.g. a UR5e model of MuJoCo Menagerie.
        arm_joints: the arm model's six joint names, base to flange ("a,b,c,d,e,f"); None = the
            world's default naming.
        arm_site: the arm model's tool site (the flange); None = the world's default naming.
        vlm_image_size: side of the frame the VLM is shown, a second render of the same camera
            (worlds with ``World.vlm_views``; others refuse it); None = the observation itself.
            The predictor and the cost never see it.
        view: stream each step to Rerun (`vlmpc.view`): "native" (the viewer; what ``--view``
            alone means), "web" (the web viewer on localhost) or a FILE.rrd to record to; None =
            no viewer. How a run is watched, not what it is: a resumed `vlmpc eval` may change it.
            The commands check it when they open the viewer (`vlmpc.view.target.parse_target`).
        planner: dotted overrides of the planner config, e.g. {"sampling.sigma": [0.3]}.
    """

    goal: str | None = field(default=None, metadata=_opt("image or language (world default)"))
    vlm: str | None = field(
        default=None,
        metadata=_opt(
            "synthetic:PRESET | oracle | openai:MODEL | replay:DIR | ... "
            "(default: the world's, synthetic:gpt4o in the shipped worlds)"
        ),
    )
    predictor: str = field(default="dmvfn", metadata=_opt("dmvfn or simulator"))
    checkpoint: str | None = field(
        default=None, metadata=_opt("DMVFN-Act checkpoint dir (default: the world's shipped)")
    )
    preset: str | None = field(default=None, metadata=_opt("planner preset (world default)"))
    goals_dir: str | None = field(
        default=None, metadata=_opt("goal instances dir (world default)", flag="--goals")
    )
    max_steps: int | None = field(
        default=None, metadata=_opt("env steps incl. the zero step (world default)")
    )
    num_samples: int | None = field(
        default=None, metadata=_opt("override the preset's N", flag="--samples")
    )
    horizon: int | None = field(default=None, metadata=_opt("override the preset's T"))
    quality: str = field(default="fast", metadata=_opt("render quality (default fast)"))
    vlm_log: str | None = field(default=None, metadata=_opt("JSONL log of network VLM calls"))
    device: str | None = field(default=None, metadata=_opt("auto | cpu | cuda | cuda:K"))
    instruction: str | None = field(default=None, metadata=_opt("a fixed instruction"))
    image_size: int | None = field(default=None, metadata=_opt("observation side (pixels)"))
    table_rgb: tuple[float, float, float] | None = field(
        default=None, metadata=_opt("table colour R,G,B in [0, 1]")
    )
    light_scale: float = field(default=1.0, metadata=_opt("light strength factor in [0, 3]"))
    appearance_suite: str | None = field(
        default=None,
        metadata=_opt("a look per instance: tablecloth3 (colour j//10 mod 3); unset: one look"),
    )
    goal_look: str = field(
        default="run",
        metadata=_opt("run: re-render goal images in the run's look; file: keep them"),
    )
    arm_model: str | None = field(
        default=None,
        metadata=_opt(
            "MJCF FILE of the robot arm in place of the world's (worlds that take one)",
            metavar="FILE",
            shown="the world's own arm",
        ),
    )
    arm_joints: tuple[str, ...] | None = field(
        default=None,
        metadata=_opt(
            "the arm model's 6 joints, base to flange", metavar="A,B,C,D,E,F", shown="UR names"
        ),
    )
    arm_site: str | None = field(
        default=None,
        metadata=_opt("the arm model's tool (flange) site", metavar="NAME", shown="UR names"),
    )
    vlm_image_size: int | None = field(
        default=None,
        metadata=_opt(
            "side (px) of a larger frame of the camera for the VLM (worlds that render one)",
            metavar="PX",
            shown="the observation",
        ),
    )
    view: str | None = field(
        default=None,
        metadata=_opt(
            "watch each step in Rerun: alone = the native viewer; web; or FILE.rrd "
            "(needs vlmpc[view])",
            nargs="?",
            const="native",
            metavar="native|web|FILE.rrd",
            shown="no viewer",
        ),
    )
    planner: Mapping[str, Any] = field(
        default_factory=dict, metadata=_opt("planner overrides", cli=False)
    )


def resolve_options(options: RunOptions, spec: World, methods: tuple[str, ...]) -> None:
    """Fills the world's defaults into ``options`` and checks it against ``spec``."""
    for name, default in (
        ("goal", spec.default_goal),
        ("preset", spec.default_preset),
        ("vlm", spec.default_vlm),
        ("max_steps", spec.max_steps),
        ("goals_dir", spec.goals_dir),
    ):
        if getattr(options, name) is None:
            object.__setattr__(options, name, default)
    if options.goal not in spec.goals:
        raise ValueError(
            f"--goal must be one of {spec.goals} for {spec.name}, got {options.goal!r}"
        )
    if options.predictor not in PREDICTORS:
        raise ValueError(
            f"--predictor must be one of {PREDICTORS}, got {options.predictor!r}"
            + did_you_mean(options.predictor, PREDICTORS)
        )
    if options.device is not None and options.device.strip().lower() not in ("auto", "cpu"):
        from vlmpc.devices import resolve_device

        resolve_device(options.device)  # once, before any episode: CUDA absent, a typo
    if options.instruction is not None and not spec.supports("task_for_instruction"):
        readers = [n for n in world_names() if get_world(n).supports("task_for_instruction")]
        raise ValueError(
            f"--instruction: the {spec.name} world does not read instructions, so it cannot "
            f"follow one (worlds that do: {', '.join(readers) or 'none'})"
        )
    presets = (*spec.presets, *spec.planner_presets)
    if options.preset not in presets:
        raise ValueError(
            f"--preset must be one of {tuple(dict.fromkeys(presets))} for {spec.name}, "
            f"got {options.preset!r}"
        )
    if options.max_steps is None or options.max_steps < 1:
        raise ValueError(f"--max-steps must be >= 1, got {options.max_steps}")
    for name in ("num_samples", "horizon", "image_size"):
        value = getattr(options, name)
        if value is not None and value < 1:
            raise ValueError(f"{flag_for(name)} must be >= 1 or unset, got {value}")
    _resolve_look(options, spec)
    _resolve_arm(options, spec)
    if options.vlm_image_size is not None and not spec.vlm_views:
        takers = [n for n in world_names() if get_world(n).vlm_views]
        raise ValueError(
            f"--vlm-image-size: the {spec.name} world shows the VLM its observation "
            f"(worlds that render a larger frame: {', '.join(takers) or 'none'})"
        )
    if not isinstance(options.planner, Mapping):
        raise ValueError(f"planner overrides must be a mapping, got {options.planner!r}")
    # fails early, naming a bad key or value; the record keeps the validated values
    checked = apply_overrides(PlannerConfig(), options.planner)
    object.__setattr__(options, "planner", {k: _value_at(checked, k) for k in options.planner})
    pixel = [m for m in methods if m in PIXEL_METHODS]
    if pixel and "image" not in spec.goals:
        raise ValueError(
            f"methods {pixel} score pixels against a goal image; the {spec.name} tasks are "
            "language instructions without goal images (use vlmpc, vlmpc-rs or vlmpc-vs)"
        )
    if pixel and options.goal == "language":
        raise ValueError(f"methods {pixel} use the pixel cost: each needs --goal image")


def _resolve_look(options: RunOptions, spec: World) -> None:
    """Checks the appearance options (one-line errors naming the flag) and the world's support."""
    from vlmpc.appearance import GOAL_LOOKS, check_light, check_suite, parse_rgb

    object.__setattr__(options, "table_rgb", parse_rgb(options.table_rgb))
    object.__setattr__(options, "light_scale", check_light(options.light_scale))
    check_suite(options.appearance_suite)
    if options.appearance_suite is not None and options.table_rgb is not None:
        raise ValueError("--table-rgb and --appearance-suite both set the table: give one")
    if options.goal_look not in GOAL_LOOKS:
        raise ValueError(f"--goal-look must be one of {GOAL_LOOKS}, got {options.goal_look!r}")
    custom = options.table_rgb is not None or options.light_scale != 1.0
    if (custom or options.appearance_suite is not None) and not spec.appearance:
        with_looks = [n for n in world_names() if get_world(n).appearance]
        raise ValueError(
            f"--table-rgb, --light-scale, --appearance-suite: the {spec.name} world has no "
            f"appearance options (worlds with them: {', '.join(with_looks) or 'none'})"
        )


def _resolve_arm(options: RunOptions, spec: World) -> None:
    """Checks that the arm options go together and that the world takes an arm model (the
    world checks the file itself, `World.validate`)."""
    if options.arm_model is None:
        if options.arm_joints is not None or options.arm_site is not None:
            raise ValueError("--arm-joints and --arm-site name parts of --arm-model FILE: give it")
        return
    if not spec.arm_models:
        takers = [n for n in world_names() if get_world(n).arm_models]
        raise ValueError(
            f"--arm-model: the {spec.name} world takes no arm model "
            f"(worlds that do: {', '.join(takers) or 'none'})"
        )
    if options.arm_joints is not None:
        object.__setattr__(options, "arm_joints", tuple(options.arm_joints))


def look_of(options: RunOptions, instance: int) -> Any:
    """The `vlmpc.appearance.Look` of ``instance`` under ``options`` (suite or fixed look)."""
    from vlmpc.appearance import Look, suite_look

    if options.appearance_suite is not None:
        return suite_look(options.appearance_suite, instance, options.light_scale)
    return Look(options.table_rgb, options.light_scale)


def run_appearance(options: RunOptions) -> dict[str, Any]:
    """What run.json says of a run's look: the fixed look, or the suite's rule and looks."""
    from vlmpc.appearance import suite_description

    if options.appearance_suite is not None:
        return suite_description(options.appearance_suite, options.light_scale)
    return dict(look_of(options, 0).as_dict(), goal_look=options.goal_look)


@dataclass(frozen=True)
class EpisodeConfig(RunOptions):
    """Everything that defines one episode: a world, a task instance, a method and the options.

    Attributes:
        env: a registered world (`vlmpc.worlds.world_names`).
        task: one of its tasks; None = the instruction's task where the world parses
            instructions, else the world's default.
        method: one of `vlmpc.config.METHODS`.
        instance: goal instance j (a row of the goal file, or a reset seed).
        seed: the planner's random seed S.
        vlm_cache: reply cache directory for network VLMs (shared by parallel episodes).
    """

    env: str = field(default_factory=default_world, metadata=_opt("world"))
    task: str | None = field(default=None, metadata=_opt("task (world default)"))
    method: str = field(default="vlmpc", metadata=_opt("planner method", choices=METHODS))
    instance: int = field(default=0, metadata=_opt("goal instance j (or reset seed)"))
    seed: int = field(default=0, metadata=_opt("planner seed S (default 0)"))
    vlm_cache: str | None = field(default=None, metadata=_opt("reply cache dir (network VLMs)"))

    def __post_init__(self) -> None:
        worlds = world_names()
        if self.env not in worlds:
            raise ValueError(
                f"--env must be one of the worlds {', '.join(worlds)}; got {self.env!r}"
                + did_you_mean(self.env, worlds)
            )
        spec = get_world(self.env, "--env")
        if self.task is not None and self.task not in spec.tasks:
            raise ValueError(
                f"--task must be one of the {spec.name} tasks {', '.join(spec.tasks)}; "
                f"got {self.task!r}" + did_you_mean(self.task, spec.tasks)
            )
        if self.instruction is not None and spec.supports("task_for_instruction"):
            asked = spec.task_for_instruction(self.instruction)
            if self.task is not None and self.task != asked:
                raise ValueError(
                    f"--task {self.task} and --instruction {self.instruction!r} disagree: the "
                    f"instruction asks for {asked} (give one of them, or both agreeing)"
                )
            object.__setattr__(self, "task", asked)
        if self.task is None:
            object.__setattr__(self, "task", spec.first_task)
        spec.check_task(str(self.task), "--task")
        if self.method not in METHODS:
            raise ValueError(
                f"--method must be one of {METHODS}, got {self.method!r}"
                + did_you_mean(self.method, METHODS)
            )
        if self.instance < 0:
            raise ValueError(f"--instance must be >= 0, got {self.instance}")
        resolve_options(self, spec, (self.method,))
        spec.validate(self.request())

    def request(self, oracle: bool | None = None, predictor_size: int | None = None) -> Any:
        """The `WorldRequest` this episode makes of its world."""
        from vlmpc.worlds import WorldRequest

        look = self.look()
        return WorldRequest(
            task=str(self.task),
            instance=self.instance,
            goals_dir=self.goals_dir,
            oracle=reads_boxes(str(self.vlm)) if oracle is None else oracle,
            quality=self.quality,
            instruction=self.instruction,
            image_size=self.image_size,
            predictor=self.predictor,
            predictor_size=predictor_size,
            table_rgb=look.table_rgb,
            light_scale=look.light_scale,
            arm_model=self.arm_model,
            arm_joints=self.arm_joints,
            arm_site=self.arm_site,
            vlm_image_size=self.vlm_image_size,
        )

    def look(self) -> Any:
        """This episode's `vlmpc.appearance.Look`."""
        return look_of(self, self.instance)

    @property
    def world(self) -> World:
        return get_world(self.env)


@dataclass(frozen=True)
class RobotOptions:
    """Which robot an episode runs on, and how (``vlmpc run --robot NAME``).

    Declared here beside the run options, and derived into flags the same way; the robot's own
    config fields (``--robot-<field>``) come from its registered config
    (`vlmpc.robots.registry.RobotSpec.config`).

    Attributes:
        robot: a registered robot; None = simulate the world.
        camera: the scene camera (`vlmpc.robots.cameras.make_camera`: "opencv:INDEX",
            "opencv:FILE", "realsense[:SERIAL]").
        dry_run: connect, observe and plan; print each action, never send it.
        goal_image: a goal image file taken by the same camera (a goal-image task).
        robot_config: the robot's config (an instance of its spec's ``config``, from the
            ``--robot-*`` fields); None = its defaults.
    """

    robot: str | None = field(
        default=None, metadata=_opt("a registered robot's name", shown="simulate")
    )
    camera: str | None = field(
        default=None,
        metadata=_opt("opencv:INDEX | opencv:FILE | realsense[:SERIAL]", shown="none"),
    )
    dry_run: bool = field(
        default=False, metadata=_opt("connect, observe and plan; print, never send")
    )
    goal_image: str | None = field(
        default=None, metadata=_opt("goal image file (same camera)", shown="none")
    )
    robot_config: Any = field(default=None, metadata=_opt("the robot's config", cli=False))


def flag_for(name: str) -> str:
    """The CLI flag of a `RunOptions` field (the configs' errors name it)."""
    f = RunOptions.__dataclass_fields__[name]
    return str(f.metadata.get("flag") or "--" + name.replace("_", "-"))


def _value_at(config: Any, dotted: str) -> Any:
    for part in dotted.split("."):
        config = getattr(config, part)
    return list(config) if isinstance(config, tuple) else config


def options_of(config: RunOptions) -> dict[str, Any]:
    """The `RunOptions` fields of a config (an `EvalConfig` or an `EpisodeConfig`)."""
    return {f.name: getattr(config, f.name) for f in fields(RunOptions)}
