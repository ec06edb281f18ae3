"""A user's UR5 / UR5e MJCF in place of the built-in arm (``--arm-model FILE``).

What the file must hold: six hinge joints, base to flange, and a site at the flange with its z
axis pointing out of it (where a gripper is mounted). They are found by the names the user
gives (``--arm-joints``, ``--arm-site``) or else by the UR naming that MuJoCo Menagerie and the
UR descriptions use: ``JOINT_NAMES`` with or without a ``_joint`` suffix ("shoulder_pan" or
"shoulder_pan_joint", ...), and the first of ``SITE_NAMES``. Any name missing is said in one
line naming the file (`read_arm`).

How it is put in the world (`build_model`), the rest of the world unchanged:

- the arm's root body (the file's body that holds the first joint's chain, with what the file
  places on it) replaces the built-in arm on the pedestal, posed in the built-in base's frame
  as the file poses it in its world; every name gets the prefix ``PREFIX`` ("arm/");
- the **world's gripper** (palm, Robotiq 2F-85-stroke fingers, the "tcp" site) is mounted on
  the file's tool site; whatever the file hangs below the tool site's body (its own gripper)
  is left out, and so are the file's actuators, sensors, tendons, equalities, contact rules,
  keyframes and lights;
- the world's controller drives the six joints as it drives the built-in ones: its position
  servos (kp 20000, kv 300, the UR5's torque limits 150 / 28 N·m) on the built-in joints'
  dynamics (armature 0.1, damping 2, in place of the file's), with gravity compensation on
  every arm body; the file's masses, inertias and joint ranges stay;
- contacts follow the world's rule: every geom of the file that collides becomes a robot geom
  (contype 2, conaffinity 0: it meets the table and every object, never the robot itself); a
  geom that collides with nothing in the file (a visual mesh) stays visual; the body of the
  first joint is excluded from the table it stands on;
- mesh and texture files are read from the file's own directory (its ``meshdir`` /
  ``texturedir``).

The IK (`kinematics.DlsIK`) then works on the loaded joints, inside their ranges, from a seed
found for this arm (`arm_seed`): the file's base may be turned any way about z and its joint
zeros need not be the built-in arm's.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco as mj
import numpy as np

from vlmpc.worlds.ur5_table.kinematics import DOWN, Q_SEED, DlsIK

__all__ = [
    "HOME",
    "JOINT_NAMES",
    "PREFIX",
    "SITE_NAMES",
    "ArmModel",
    "arm_seed",
    "build_model",
    "read_arm",
]

JOINT_NAMES = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")
SITE_NAMES = ("attachment_site", "tool0", "flange")
PREFIX = "arm/"
HOME = np.array([0.45, 0.0, 0.20])  # the middle of the seeded starts' tool positions (`start`)
_HAND_PREFIX = "hand/"
_SERVO_KP, _SERVO_KV = 20000.0, 300.0  # the built-in arm's servos (`scene`)
_ARMATURE, _DAMPING = 0.1, 2.0  # the built-in arm's joints (`scene`)
_TORQUE = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)  # N·m, the UR5's joint torque limits


@dataclass(frozen=True)
class ArmModel:
    """A checked arm model file.

    Attributes:
        path: the file as the user named it.
        joints: the file's six arm joint names, base to flange.
        site: the file's tool site.
        sha256: the file's content hash (the record names the arm it ran).
    """

    path: str
    joints: tuple[str, ...]
    site: str
    sha256: str

    @property
    def world_joints(self) -> tuple[str, ...]:
        """The joints' names in the world's model."""
        return tuple(PREFIX + j for j in self.joints)


def _fail(path: str, why: str) -> ValueError:
    return ValueError(f"--arm-model {path}: {why}")


def _spec(path: str) -> mj.MjSpec:
    if not Path(path).is_file():
        raise _fail(path, "no such file")
    try:
        return mj.MjSpec.from_file(str(path))
    except ValueError as err:  # MuJoCo's parse error, first line
        raise _fail(path, f"not a MuJoCo model ({str(err).strip().splitlines()[0]})") from None


def read_arm(
    path: str, joints: Sequence[str] | None = None, site: str | None = None
) -> tuple[ArmModel, mj.MjSpec]:
    """The checked `ArmModel` of ``path`` and its parsed spec.

    Args:
        path: the MJCF file.
        joints: the six arm joint names, base to flange; None = ``JOINT_NAMES`` (each with or
            without "_joint").
        site: the tool site's name; None = the first of ``SITE_NAMES`` in the file.

    Raises:
        ValueError: one line naming the file and what is missing or wrong (joints not found,
            not hinges, not one chain to the site; no tool site).
    """
    spec = _spec(path)
    names = {j.name for j in spec.joints}
    if joints is not None:
        joints = tuple(str(j) for j in joints)
        if len(joints) != 6:
            raise ValueError(f"--arm-joints must name 6 joints, base to flange; got {len(joints)}")
        missing = [j for j in joints if j not in names]
        found = list(joints)
    else:
        found, missing = [], []
        for base in JOINT_NAMES:
            hit = next((n for n in (base, f"{base}_joint") if n in names), None)
            if hit is None:
                missing.append(base)
            else:
                found.append(hit)
    if missing:
        how = "" if joints is not None else " (with or without _joint; or give --arm-joints)"
        raise _fail(path, f"no joint {', '.join(missing)}{how}")
    not_hinge = [j for j in found if spec.joint(j).type != mj.mjtJoint.mjJNT_HINGE]
    if not_hinge:
        raise _fail(path, f"the arm joints {', '.join(not_hinge)} are not hinges")
    sites = {s.name for s in spec.sites}
    chosen = site if site is not None else next((s for s in SITE_NAMES if s in sites), None)
    if chosen is None or chosen not in sites:
        wanted = site if site is not None else " or ".join(SITE_NAMES)
        hint = "" if site is not None else " (or give --arm-site)"
        raise _fail(path, f"no tool site {wanted}{hint}")
    chain = _chain(spec, chosen)
    off = [j for j in found if spec.joint(j).parent.name not in chain]
    if off:
        raise _fail(path, f"the joints {', '.join(off)} are not on the chain to the site {chosen}")
    order = [chain.index(spec.joint(j).parent.name) for j in found]
    if order != sorted(order):
        raise _fail(path, "the arm joints are not in order from the base to the site")
    extra = [
        j.name or "(unnamed)"
        for j in spec.joints
        if j.name not in found and _on_arm(j.parent, chain)
    ]
    if extra:
        raise _fail(path, f"joints besides the six on the arm: {', '.join(extra)}")
    digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    return ArmModel(str(path), tuple(found), chosen, digest), spec


def _chain(spec: mj.MjSpec, site: str) -> list[str]:
    """The bodies from the file's root body (a child of its world) to the site's body."""
    body = spec.site(site).parent
    chain = []
    while body.name != "world":
        chain.append(body.name)
        body = body.parent
    return chain[::-1]


def _on_arm(body: mj.MjsBody, chain: list[str]) -> bool:
    """Whether ``body`` comes into the world with the arm: under its root body and not below
    the tool site's body (what hangs there is left out, `_strip`)."""
    path = []
    while body.name != "world":
        path.append(body.name)
        body = body.parent
    if not path or path[-1] != chain[0]:
        return False  # another body of the file's world
    below_tool = chain[-1] in path[1:]
    return not below_tool


def _absolute_files(spec: mj.MjSpec, path: str) -> None:
    """Mesh and texture files relative to the arm file's directory, as MuJoCo reads them there
    (the world's model lives elsewhere)."""
    here = Path(path).resolve().parent
    for assets, folder in ((spec.meshes, spec.meshdir), (spec.textures, spec.texturedir)):
        for asset in assets:
            if asset.file and not Path(asset.file).is_absolute():
                asset.file = str(here / (folder or "") / asset.file)


def _strip(spec: mj.MjSpec, arm: ArmModel) -> mj.MjsBody:
    """Leaves the file's arm chain alone in its spec; returns its root body."""
    chain = _chain(spec, arm.site)
    for kind in (
        spec.actuators,
        spec.sensors,
        spec.tendons,
        spec.equalities,
        spec.excludes,
        spec.pairs,
        spec.keys,
    ):
        for element in list(kind):
            spec.delete(element)
    tool_body = spec.body(chain[-1])
    for child in list(tool_body.bodies):  # the file's own gripper: the world mounts its own
        spec.delete(child)
    return spec.body(chain[0])


def build_model(xml: str, arm: ArmModel, spec: mj.MjSpec) -> mj.MjModel:
    """The world of ``xml`` (`scene.build_mjcf`) with ``arm`` (read by `read_arm`, ``spec`` its
    parsed file) in place of the built-in arm; see the module docstring for what changes."""
    world = mj.MjSpec.from_string(xml)
    hand_source = world.copy()  # the built-in gripper, mounted on the file's site below
    world.delete(world.body("link1"))  # the built-in arm, its gripper with it
    for element in [*world.actuators, *world.excludes]:
        world.delete(element)
    _absolute_files(spec, arm.path)
    root = _strip(spec, arm)
    mounted = world.body("base").add_frame().attach_body(root, PREFIX, "")
    for body in [mounted, *mounted.find_all(mj.mjtObj.mjOBJ_BODY)]:
        body.gravcomp = 1.0
    for geom in mounted.find_all(mj.mjtObj.mjOBJ_GEOM):
        if geom.contype or geom.conaffinity:
            geom.contype, geom.conaffinity = 2, 0  # the world's robot class
    for name in arm.world_joints:  # the servos below are tuned for the built-in joints' dynamics
        joint = world.joint(name)
        joint.armature = _ARMATURE
        joint.damping = [_DAMPING, 0.0, 0.0]  # MuJoCo 4: damping and its two extra terms
    first = world.joint(PREFIX + arm.joints[0]).parent
    world.add_exclude(bodyname1="world", bodyname2=first.name)
    for name, torque in zip(arm.world_joints, _TORQUE, strict=True):
        world.add_actuator(
            name=name,
            target=name,
            trntype=mj.mjtTrn.mjTRN_JOINT,
            gaintype=mj.mjtGain.mjGAIN_FIXED,
            biastype=mj.mjtBias.mjBIAS_AFFINE,
            gainprm=[_SERVO_KP] + [0.0] * 9,
            biasprm=[0.0, -_SERVO_KP, -_SERVO_KV] + [0.0] * 7,
            forcelimited=1,
            forcerange=[-torque, torque],
        )
    # the finger servos come with the hand, after the arm's: ctrl = (6 arm, 2 fingers) as built in
    hand = world.site(PREFIX + arm.site).attach_body(hand_source.body("hand"), _HAND_PREFIX, "")
    renamed = [hand, *hand.find_all(mj.mjtObj.mjOBJ_BODY), *hand.find_all(mj.mjtObj.mjOBJ_GEOM)]
    renamed += [*hand.find_all(mj.mjtObj.mjOBJ_JOINT), *hand.find_all(mj.mjtObj.mjOBJ_SITE)]
    for element in [*renamed, *world.actuators]:
        element.name = element.name.removeprefix(_HAND_PREFIX)
    for actuator in world.actuators:
        actuator.target = actuator.target.removeprefix(_HAND_PREFIX)
    try:
        return world.compile()
    except ValueError as err:
        raise _fail(arm.path, f"does not compile in the world ({str(err).strip()})") from None


def arm_seed(model: mj.MjModel, arm: ArmModel) -> np.ndarray:
    """(6,) joint angles with the tcp at ``HOME``, tool down and the elbow up, for ``arm``.

    Tries the built-in seed turned about the base by quarter turns (a file's base may face any
    way) and with the lift, elbow and first wrist joint mirrored (joint axes the other way),
    and keeps the solution whose elbow stands highest.

    Raises:
        ValueError: no candidate reaches ``HOME`` within 1 mm with the tool down.
    """
    ik = DlsIK(model, arm.world_joints, limited=True)
    elbow = model.joint(arm.world_joints[2]).id
    best: tuple[float, np.ndarray] | None = None
    for mirror in (1.0, -1.0):
        for turn in range(4):
            seed = Q_SEED * np.array([1.0, mirror, mirror, mirror, 1.0, 1.0])
            seed = seed + np.array([turn * math.pi / 2, 0, 0, 0, 0, 0])
            q, err = ik.solve(HOME, seed, iters=300)
            down = np.abs(ik.tool_rotation() - DOWN).max() < 1e-3
            if err > 1e-3 or not down:
                continue
            height = float(ik.data.xanchor[elbow][2])
            if best is None or height > best[0]:
                best = (height, q)
    if best is None:
        raise _fail(
            arm.path,
            f"the tool cannot reach {HOME.tolist()} pointing down: is the site {arm.site} at the "
            "flange of a UR5-sized arm?",
        )
    return best[1]
