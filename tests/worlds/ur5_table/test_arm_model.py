"""``--arm-model FILE``: a user's UR5-like MJCF in place of the built-in arm of the UR5 tabletop.

The model here is written by the test: six hinges named as UR models name them, capsules, a
flange site, laid out as MuJoCo Menagerie lays out its UR5e (base turned 90° about z, joint
axes along body y, so its joint zeros and base yaw are not the built-in arm's), with a light,
a floor, an actuator, a keyframe and a small gripper of its own that the world leaves out.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import mujoco as mj
import numpy as np
import pytest

from vlmpc.cli import main
from vlmpc.evaluation.compose import build_episode
from vlmpc.evaluation.options import EpisodeConfig
from vlmpc.worlds.ur5_table import WORLD
from vlmpc.worlds.ur5_table.arm_model import PREFIX, read_arm
from vlmpc.worlds.ur5_table.env import UR5TableEnv
from vlmpc.worlds.ur5_table.kinematics import DOWN
from vlmpc.worlds.ur5_table.mechanics import robot_touches_object

JOINTS = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")


def _arm_xml(suffix: str = "_joint", site: str = "attachment_site", drop: str = "") -> str:
    """A UR5e-sized arm of capsules; ``drop`` leaves that joint out."""
    name = {j: f"{j}{suffix}" for j in JOINTS}
    joint = {j: "" if j == drop else f'<joint name="{name[j]}"{{}}/>' for j in JOINTS}
    z = ' axis="0 0 1"'
    return f"""<mujoco model="ur5_like">
  <compiler angle="radian" autolimits="true"/>
  <default><joint axis="0 1 0" range="-6.28319 6.28319" damping="5"/></default>
  <worldbody>
    <light name="spot" pos="0 -1 2"/>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <body name="base" quat="1 0 0 1">
      <geom name="base_geom" type="cylinder" size="0.06 0.04" pos="0 0 0.04"/>
      <body name="shoulder_link" pos="0 0 0.163">
        {joint["shoulder_pan"].format(z)}
        <geom name="shoulder_geom" type="capsule" size="0.06 0.06" pos="0 0 -0.04"/>
        <body name="upper_arm_link" pos="0 0.138 0" quat="1 0 1 0">
          {joint["shoulder_lift"].format("")}
          <geom name="upper_arm_geom" type="capsule" size="0.05 0.2" pos="0 0 0.2"/>
          <body name="forearm_link" pos="0 -0.131 0.425">
            {joint["elbow"].format(' range="-3.1415 3.1415"')}
            <geom name="forearm_geom" type="capsule" size="0.038 0.19" pos="0 0 0.2"/>
            <body name="wrist_1_link" pos="0 0 0.392" quat="1 0 1 0">
              {joint["wrist_1"].format("")}
              <geom name="wrist_1_geom" type="capsule" pos="0 0.05 0" quat="1 1 0 0"
                    size="0.04 0.07"/>
              <body name="wrist_2_link" pos="0 0.127 0">
                {joint["wrist_2"].format(z)}
                <geom name="wrist_2_geom" type="capsule" size="0.04 0.06" pos="0 0 0.04"/>
                <body name="wrist_3_link" pos="0 0 0.1">
                  {joint["wrist_3"].format("")}
                  <geom name="flange_geom" type="cylinder" pos="0 0.08 0" quat="1 1 0 0"
                        size="0.04 0.02"/>
                  <geom name="label" type="sphere" size="0.01" contype="0" conaffinity="0"/>
                  <site name="{site}" pos="0 0.1 0" quat="-1 1 0 0"/>
                  <body name="own_gripper" pos="0 0.12 0">
                    <joint name="own_finger" type="slide"/>
                    <geom name="own_finger" type="box" size="0.01 0.01 0.01"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator><position name="elbow_servo" joint="{name["elbow"]}" kp="100"/></actuator>
</mujoco>
"""


@pytest.fixture(scope="module")
def arm_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("arm") / "ur5_like.xml"
    path.write_text(_arm_xml())
    return path


@pytest.fixture(scope="module")
def arm_env(arm_file: Path) -> Iterator[UR5TableEnv]:
    env = UR5TableEnv("put_banana", arm=read_arm(str(arm_file))[0])
    yield env
    env.close()


def test_the_world_builds_with_the_files_joints_and_the_worlds_gripper(
    arm_env: UR5TableEnv,
) -> None:
    m = arm_env.model
    assert arm_env.arm_joints == tuple(f"{PREFIX}{j}_joint" for j in JOINTS)
    hinges = [m.joint(j).type for j in arm_env.arm_joints]
    assert all(t == mj.mjtJoint.mjJNT_HINGE for t in hinges)
    names = {m.joint(j).name for j in range(m.njnt)}
    assert not {f"j{i}" for i in range(1, 7)} & names  # the built-in arm is gone
    assert f"{PREFIX}own_finger" not in names  # the file's gripper is left out
    assert {"finger_left", "finger_right"} <= names and m.site("tcp").id >= 0
    actuators = [m.actuator(i).name for i in range(m.nu)]
    assert actuators == [*arm_env.arm_joints, "finger_left", "finger_right"]
    assert m.nlight == 1 and m.nkey == 0  # the world's sun (no lamp in this task), no keyframe
    # the world's collision rule: every colliding robot geom meets the table and objects
    # (contype 2, conaffinity 0: never the robot itself); the file's visual geom stays visual
    robot = arm_env._parts.contacts.robot
    colliding = [g for g in robot if m.geom(g).name != f"{PREFIX}label"]
    file_geoms = ("base", "shoulder", "upper_arm", "forearm", "wrist_1", "wrist_2")
    expected = {f"{PREFIX}{g}_geom" for g in file_geoms} | {f"{PREFIX}flange_geom"}
    assert {m.geom(g).name for g in colliding} == expected | {"palm", "finger_left", "finger_right"}
    assert all(m.geom_contype[g] == 2 and m.geom_conaffinity[g] == 0 for g in colliding)
    label = m.geom(f"{PREFIX}label").id
    assert m.geom_contype[label] == 0 and m.geom_conaffinity[label] == 0


def test_the_ik_reaches_targets_with_the_loaded_arm(arm_env: UR5TableEnv) -> None:
    for target in ([0.45, 0.0, 0.20], [0.60, -0.20, 0.05], [0.40, 0.25, 0.12]):
        q, err = arm_env.ik(np.array(target), arm_env._ik.seed)
        assert err < 1e-4
        assert np.allclose(arm_env.fk(q), target, atol=1e-4)
        assert np.abs(arm_env._ik.tool_rotation() - DOWN).max() < 1e-3


def test_a_step_moves_the_tool_to_the_target_with_the_loaded_arm(arm_env: UR5TableEnv) -> None:
    arm_env.reset(seed=3)
    start = arm_env.positions()["end_effector"]
    for _ in range(3):
        out = arm_env.step(np.array([1.0, -1.0, -0.5, 1.0]))
    assert not out.info["unstable"]
    moved = arm_env.positions()["end_effector"] - start
    assert np.allclose(moved, [0.09, -0.09, -0.045], atol=0.01)


def test_the_scripted_solver_grasps_and_succeeds_with_the_loaded_arm(
    arm_env: UR5TableEnv,
) -> None:
    solve = WORLD.scripted_policy(task="put_banana")
    obs = arm_env.reset(seed=0)
    held = False
    for _ in range(60):
        out = arm_env.step(solve(obs))
        obs = out.observation
        held = held or arm_env.held() == "banana"
        if out.success:
            break
    assert held and out.success


def test_a_collision_of_the_loaded_arm_with_an_object_is_seen(arm_env: UR5TableEnv) -> None:
    arm_env.reset(seed=0)
    m, d = arm_env.model, arm_env.data
    forearm = d.geom_xpos[m.geom(f"{PREFIX}forearm_geom").id]
    qa, _ = arm_env._parts.free["bowl"]
    d.qpos[qa : qa + 3] = (forearm[0], forearm[1], forearm[2] - 0.03)
    mj.mj_forward(m, d)
    assert robot_touches_object(m, d, arm_env._parts.contacts)


def test_an_episode_of_a_goal_instance_starts_with_the_loaded_arm(arm_file: Path) -> None:
    config = EpisodeConfig(
        env="ur5_table",
        task="put_banana",
        vlm="oracle",
        predictor="simulator",
        max_steps=2,
        num_samples=4,
        horizon=2,
        arm_model=str(arm_file),
    )
    episode = build_episode(config)
    try:
        env = episode.env
        assert isinstance(env, UR5TableEnv)
        assert env.arm_joints[0] == f"{PREFIX}shoulder_pan_joint"
        env.reset(state=episode.reset_state)
        goals = WORLD.load_goals(directory=str(WORLD.goal_folder()), task="put_banana")
        stored = goals.start_states[0]
        tool_target = stored[-(10 + 36) : -(7 + 36)]  # `state`: EXTRA starts with it
        assert np.allclose(env.positions()["end_effector"], tool_target, atol=2e-3)
        assert episode.description["arm_model"]["joints"][0] == "shoulder_pan_joint"
    finally:
        episode.env.close()


def test_names_without_the_joint_suffix_and_given_names_are_found(tmp_path: Path) -> None:
    bare = tmp_path / "bare.xml"
    bare.write_text(_arm_xml(suffix="", site="tool0"))
    arm, _ = read_arm(str(bare))
    assert arm.joints == JOINTS and arm.site == "tool0"
    odd = tmp_path / "odd.xml"
    odd.write_text(_arm_xml(suffix="_j", site="mount"))
    names = [f"{j}_j" for j in JOINTS]
    arm, _ = read_arm(str(odd), names, "mount")
    assert arm.joints == tuple(names) and arm.site == "mount"


@pytest.mark.parametrize(
    ("xml", "joints", "site", "message"),
    [
        (_arm_xml(drop="elbow"), None, None, r"^--arm-model \S+: no joint elbow \(with or without"),
        (_arm_xml(site="f"), None, None, r"no tool site attachment_site or tool0 or flange \("),
        (_arm_xml(), None, "nowhere", r"^--arm-model \S+: no tool site nowhere$"),
        (_arm_xml(), ["a", "b", "c", "d", "e", "f"], None, r"no joint a, b, c, d, e, f$"),
        (_arm_xml(), ["a"], None, r"^--arm-joints must name 6 joints"),
        ("<mujoco><worldbody><body", None, None, r"^--arm-model \S+: not a MuJoCo model"),
    ],
)
def test_errors_name_the_file_and_what_is_missing(
    tmp_path: Path, xml: str, joints: list[str] | None, site: str | None, message: str
) -> None:
    path = tmp_path / "arm.xml"
    path.write_text(xml)
    with pytest.raises(ValueError, match=message) as info:
        read_arm(str(path), joints, site)
    assert "\n" not in str(info.value)
    if message.startswith("^--arm-model"):
        assert str(path) in str(info.value)


def test_the_cli_refuses_in_one_line(
    tmp_path: Path, arm_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = ["--out", str(tmp_path / "run")]
    cases = [
        (["--env", "toy", "--arm-model", str(arm_file)], "the toy world takes no arm model"),
        (["--env", "ur5_table", "--arm-model", str(tmp_path / "none.xml")], "no such file"),
        (["--env", "ur5_table", "--arm-site", "tool0"], "--arm-joints and --arm-site name parts"),
        (
            ["--env", "ur5_table", "--arm-model", str(arm_file), "--arm-site", "x"],
            f"--arm-model {arm_file}: no tool site x",
        ),
    ]
    for argv, message in cases:
        assert main(["run", *argv, *out]) == 2
        err = capsys.readouterr().err.strip()
        assert message in err and len(err.splitlines()) == 1, err
        assert not (tmp_path / "run").exists()


def test_a_run_with_an_arm_model_replays_identically(
    tmp_path: Path, arm_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    joints = ",".join(f"{j}_joint" for j in JOINTS)
    argv = ["--env", "ur5_table", "--task", "put_banana", "--vlm", "oracle", "--max-steps", "2"]
    argv += ["--predictor", "simulator", "--samples", "4", "--horizon", "2", "--out", str(out)]
    argv += ["--arm-model", str(arm_file), "--arm-joints", joints, "--arm-site", "attachment_site"]
    assert main(["run", *argv]) == 0
    record = json.loads((out / "episode.json").read_text())
    assert record["world_request"]["arm_model"] == str(arm_file)
    assert record["arm_model"]["sha256"] == read_arm(str(arm_file))[0].sha256
    capsys.readouterr()
    assert main(["replay", str(out)]) == 0
    assert capsys.readouterr().out.startswith("identical over")
