"""MJCF of the UR5 tabletop world (paper Fig. 7), built in Python from simple geoms.

World frame: the robot base stands on the table top at the origin, z up; the arm reaches towards
+x, over the objects' area x ∈ ≈[0.35, 0.70] m, y ∈ ≈[−0.25, 0.25] m. The table surface is z = 0.

- **UR5**: six hinge joints placed by the standard DH parameters of the UR5 (REFERENCE.md §9):
  body i+1 sits at (a_i, 0, d_i) in body i's frame, turned by R_x(α_i); each joint turns about
  its body's z. The base is turned by π about z so that the DH zero pose reaches towards +x.
  Links are capsules along each DH segment, driven by stiff position servos (kp 20000 N·m/rad:
  sub-millimetre tracking of a 3 cm step) with gravity compensation and the UR5's joint torque
  limits (150 N·m for joints 1–3, 28 N·m for 4–6).
- **Gripper**: a parallel gripper with the stroke of a Robotiq 2F-85 (85 mm between the pads,
  ``FINGER_OPEN`` = 42.5 mm a finger) and a grip force of ``GRIP_FORCE`` = 60 N a finger (the
  2F-85 grips with 20–235 N): each finger slide is driven by a position servo aimed 3 cm past
  closed whose force is clipped to ±``GRIP_FORCE``, so a finger stopped by an object presses on
  it with the full force; the slide's damping (100 N·s/m, integrated implicitly) limits the
  closing speed to ≈ 0.4 m/s (a real 2F-85 closes at up to 0.15 m/s; ours closes within one
  0.1 s control step). The pads are rubber-like (friction 1.5, torsional 0.005 m, condim 4).
  The tool centre point (site "tcp") lies between the pads, ``TCP_ABOVE_TIPS`` above the
  fingertips. Objects are held by friction alone: nothing attaches them.
- **Contacts** (contype/conaffinity): every arm, hand and finger geom has contype 2 and
  conaffinity 0, every object and the tablecloth conaffinity 3; so the robot collides with the
  table and every object, never with itself (the link next to the base is also excluded from
  the table it stands on).
- **Objects** (only the task's own are built): ``towel`` (a thin cloth of rigid strips chained by
  hinges along the jaws' axis, its middle one a raised fold the jaws pinch; or a deformable
  MuJoCo flex cloth the jaws pinch off the table, `ur5_table.cloth`), ``banana`` (three capsules
  on an arc), ``bowl`` (a bottom and a ring of wall boxes), ``lamp`` (heavy base, pole, shade,
  bulb, a spring-loaded push switch on a slide joint, a spot light that is switched on with it),
  ``bottle`` and the ``water`` patch: a grid of flat cells without collision, each made
  invisible (alpha 0, the tablecloth shows) when wiped.
- **Camera** "front": in front of the platform, facing the robot, looking down at the table
  (pose in `ur5_table.camera`).
"""

from __future__ import annotations

import math

import numpy as np

from vlmpc.worlds.ur5_table.camera import CAMERA_FOVY, CAMERA_POS, CAMERA_TARGET, camera_axes

__all__ = [
    "BOWL_INNER_RADIUS",
    "BOWL_WALL_TOP",
    "CAMERA_POS",
    "CAMERA_TARGET",
    "DH",
    "FINGER_CLOSED",
    "FINGER_OPEN",
    "FLEX_GRID",
    "FLEX_RADIUS",
    "GRIP_FORCE",
    "SWITCH_POS",
    "SWITCH_TOP",
    "TABLECLOTHS",
    "TCP_ABOVE_TIPS",
    "TOWEL_KINDS",
    "TOWEL_STRIPS",
    "WATER_CELL",
    "WATER_GRID",
    "build_mjcf",
    "camera_axes",
]

# UR5 standard DH (d, a, alpha) per joint, metres / radians (public specification)
DH: tuple[tuple[float, float, float], ...] = (
    (0.089159, 0.0, math.pi / 2),
    (0.0, -0.425, 0.0),
    (0.0, -0.39225, 0.0),
    (0.10915, 0.0, math.pi / 2),
    (0.09465, 0.0, -math.pi / 2),
    (0.0823, 0.0, 0.0),
)
LINK_RADII = (0.06, 0.05, 0.04, 0.035, 0.035, 0.032)

TABLECLOTHS: dict[str, tuple[float, float, float]] = {
    "grey": (0.62, 0.62, 0.64),
    "green": (0.33, 0.55, 0.37),
    "brown": (0.56, 0.41, 0.29),
}
TOWEL_KINDS = ("articulated", "flex")
FLEX_GRID = (9, 8)  # vertices along x and y of the flex towel (the smallest that drapes and
# can be pinched: docs/results/ur5_table/physics.md, "The deformable towel")
FLEX_RADIUS = 0.003  # m: its vertices' and triangles' collision radius (a 6 mm thick cloth)

PALM_LENGTH = 0.05  # flange -> finger roots (m)
FINGER_HALF = (0.011, 0.005, 0.03)  # finger box half sizes (x, y across the jaws, z)
FINGER_CLOSED = FINGER_HALF[1]  # finger centre offset from the hand axis when closed: pads meet
FINGER_OPEN = 0.0425  # slide travel each side: 85 mm between the pads, a Robotiq 2F-85's stroke
GRIP_FORCE = 40.0  # N a finger (a 2F-85 grips with 20-235 N)
FINGER_PUSH = 0.03  # m: the finger servos aim this far past closed, so that they press
TCP_ABOVE_TIPS = 0.01
TCP_FROM_FLANGE = PALM_LENGTH + 2 * FINGER_HALF[2] - TCP_ABOVE_TIPS

TOWEL_STRIPS = 5  # strips of the articulated towel, chained outwards from the middle one
TOWEL_STRIP = (0.065, 0.015, 0.002)  # half sizes: 13 cm along x, 3 cm along y, 4 mm thick
TOWEL_FOLD = (0.055, 0.015)  # the middle strip, a rolled fold: half length along x, radius
WATER_GRID = 6  # cells per side
WATER_CELL = 0.02  # cell side (m): a 12 cm square patch
BOWL_INNER_RADIUS = 0.07
BOWL_WALL_TOP = 0.045
LAMP_BASE = (0.06, 0.015)  # radius, half height
SWITCH_POS = (0.0, 0.15)  # switch centre in the lamp's frame (m): beside the lamp, clear of
# its head for the hand (the arm collides with the lamp)
SWITCH_BOX_HALF = (0.035, 0.035, 0.015)
SWITCH_HALF = (0.025, 0.008)  # radius, half height
SWITCH_TOP = 2 * SWITCH_BOX_HALF[2] + 2 * SWITCH_HALF[1]  # table -> switch top, unpressed


def _rgb(c: tuple[float, float, float]) -> str:
    return f"{c[0]:.4f} {c[1]:.4f} {c[2]:.4f}"


def _quat_x(angle: float) -> str:
    return f"{math.cos(angle / 2):.9f} {math.sin(angle / 2):.9f} 0 0"


def _arm_xml() -> str:
    """Nested bodies link1..link6 and the gripper, closing tags included."""
    parts: list[str] = []
    for i, (d, a, _alpha) in enumerate(DH):
        n = i + 1
        r = LINK_RADII[i]
        # the segment to the next frame, drawn in this body's frame before its R_x(α)
        seg = (
            f'<geom name="link{n}" type="capsule" fromto="0 0 0 {a} 0 {d}" size="{r}" '
            'material="arm" class="robot"/>'
            if abs(a) + abs(d) > 0
            else ""
        )
        joint_geom = (
            f'<geom name="joint{n}" type="cylinder" size="{r * 1.05} {r}" material="joint" '
            'class="robot"/>'
        )
        parts.append(
            f'<body name="link{n}" pos="{DH[i - 1][1] if i else 0} 0 {DH[i - 1][0] if i else 0}"'
            f' quat="{_quat_x(DH[i - 1][2]) if i else "1 0 0 0"}" gravcomp="1">'
            f'<joint name="j{n}" axis="0 0 1" range="-6.2832 6.2832" armature="0.1" damping="2"/>'
            f"{joint_geom}{seg}"
        )
    d6, a6, al6 = DH[-1]
    fh = FINGER_HALF
    z_f = PALM_LENGTH + fh[2]
    fingers = "".join(
        f'<body name="finger_{side}" pos="0 {sgn * FINGER_CLOSED} {z_f}" gravcomp="1">'
        f'<joint name="finger_{side}" type="slide" axis="0 {sgn} 0" range="0 {FINGER_OPEN}" '
        # stiff limits: MuJoCo's default soft limit lets the grip force push a light finger
        # 2 cm past closed
        'armature="0.05" damping="100" solreflimit="0.008 1" solimplimit="0.99 0.999 0.001"/>'
        f'<geom name="finger_{side}" type="box" size="{fh[0]} {fh[1]} {fh[2]}" material="finger" '
        'class="pad" mass="0.05"/></body>'
        for side, sgn in (("left", 1), ("right", -1))
    )
    parts.append(
        f'<body name="hand" pos="{a6} 0 {d6}" quat="{_quat_x(al6)}" gravcomp="1">'
        '<geom name="palm" type="box" pos="0 0 0.025" size="0.025 0.05 0.025" material="joint" '
        'class="robot" mass="0.4"/>'
        f'<site name="tcp" pos="0 0 {TCP_FROM_FLANGE}" size="0.005" rgba="1 0 0 0"/>'
        f"{fingers}</body>"
    )
    return "".join(parts) + "</body>" * len(DH)


def _towel_articulated(colour: str) -> str:
    # chained along y (the jaws' axis): the jaws close across the fold in the middle
    hx, hy, hz = TOWEL_STRIP
    fx, fr = TOWEL_FOLD
    k = (TOWEL_STRIPS - 1) // 2
    strip = (
        f'type="box" size="{hx} {hy} {hz}" material="towel" mass="0.01" class="object" '
        'friction="1.0 0.01 0.0001"'
    )

    def chain(side: int, depth: int) -> str:
        if depth > k:
            return ""
        name = f"towel_{'l' if side < 0 else 'r'}{depth}"
        # the first strip hangs off the fold's foot; each next one off the strip before it
        pos = f"0 {side * (fr + hy)} {hz - fr}" if depth == 1 else f"0 {side * 2 * hy} 0"
        return (
            f'<body name="{name}" pos="{pos}">'
            f'<joint name="{name}" axis="1 0 0" pos="0 {-side * hy} 0" range="-2.6 2.6" '
            'stiffness="0.002" damping="0.002" armature="0.0002"/>'
            f'<geom name="{name}" {strip}/>{chain(side, depth + 1)}</body>'
        )

    del colour
    return (
        f'<body name="towel" pos="0.5 0 {fr}"><freejoint name="towel"/>'
        f'<geom name="towel_c" type="capsule" fromto="{-fx} 0 0 {fx} 0 0" size="{fr}" '
        'material="towel" mass="0.015" class="object" friction="1.0 0.01 0.0001"/>'
        f"{chain(-1, 1)}{chain(1, 1)}</body>"
    )


def _towel_flex() -> str:
    # the rigid towel's footprint (15 x 14 cm), FLEX_GRID vertices of 3 mm radius with
    # inextensible edges; no bending stiffness: it drapes (`ur5_table.cloth`)
    nx, ny = FLEX_GRID
    return (
        f'<flexcomp name="towel" type="grid" count="{nx} {ny} 1" '
        f'spacing="{0.15 / (nx - 1):.5f} {0.14 / (ny - 1):.5f} 0.02" pos="0.5 0 {FLEX_RADIUS}" '
        f'radius="{FLEX_RADIUS}" dim="2" mass="0.06" rgba="0.85 0.30 0.35 1">'
        '<edge equality="true" damping="0.001"/>'
        # contacts stiffer than MuJoCo's default (10 ms, not 20): with the default the 0.8 g
        # vertices squeezed between the pads chatter (a hanging cloth never came to rest on one
        # of four pinches), and softer ones let a shaken cloth slip out and fall through the
        # tablecloth (4 of 5 pinches, measured, 2026-12-24)
        '<contact condim="3" friction="1.0 0.01 0.0001" solref="0.01 1" '
        'selfcollide="none" contype="1" conaffinity="3"/></flexcomp>'
    )


def _banana() -> str:
    r = 0.016
    caps = [
        ((-0.025, 0.0), (0.025, 0.0)),
        ((0.025, 0.0), (0.052, 0.016)),
        ((-0.025, 0.0), (-0.052, 0.016)),
    ]
    geoms = "".join(
        f'<geom name="banana_{i}" type="capsule" fromto="{a[0]} {a[1]} 0 {b[0]} {b[1]} 0" '
        f'size="{r if i == 0 else r * 0.85}" material="banana" class="object" mass="0.04" '
        'condim="6" friction="0.8 0.01 0.002"/>'
        for i, (a, b) in enumerate(caps)
    )
    return f'<body name="banana" pos="0.5 0 {r}"><freejoint name="banana"/>{geoms}</body>'


def _bowl() -> str:
    n = 14
    r_wall = BOWL_INNER_RADIUS + 0.005
    half_len = r_wall * math.pi / n * 1.15
    hz = BOWL_WALL_TOP / 2
    walls = "".join(
        f'<geom name="bowl_w{i}" type="box" pos="{r_wall * math.cos(a):.5f} '
        f'{r_wall * math.sin(a):.5f} {hz}" euler="0 0 {a:.5f}" size="0.005 {half_len:.5f} {hz}" '
        'material="bowl" class="prop" mass="0.02"/>'
        for i, a in enumerate(2 * math.pi * np.arange(n) / n)
    )
    return (
        '<body name="bowl" pos="0.5 0.1 0"><freejoint name="bowl"/>'
        f'<geom name="bowl_bottom" type="cylinder" pos="0 0 0.004" size="{r_wall} 0.004" '
        f'material="bowl" class="prop" mass="0.1"/>{walls}</body>'
    )


def _lamp() -> str:
    br, bh = LAMP_BASE
    sr, sh = SWITCH_HALF
    sx, sy = SWITCH_POS
    bx = SWITCH_BOX_HALF
    return (
        '<body name="lamp" pos="0.5 0 0"><freejoint name="lamp"/>'
        f'<geom name="lamp_base" type="cylinder" pos="0 0 {bh}" size="{br} {bh}" '
        'material="lampbody" class="prop" mass="2.0"/>'
        '<geom name="lamp_pole" type="capsule" fromto="-0.02 0 0.03 -0.02 0 0.30" size="0.01" '
        'material="lampbody" class="prop" mass="0.2"/>'
        '<geom name="lamp_arm" type="capsule" fromto="-0.02 0 0.30 0.03 0 0.30" size="0.008" '
        'material="lampbody" class="prop" mass="0.05"/>'
        '<geom name="lamp_shade" type="cylinder" pos="0.04 0 0.285" size="0.045 0.02" '
        'material="shade" class="prop" mass="0.05"/>'
        '<geom name="bulb" type="sphere" pos="0.05 0 0.25" size="0.03" material="bulb_off" '
        'class="prop" mass="0.01"/>'
        '<light name="lamp_light" mode="fixed" pos="0.05 0 0.23" dir="0.3 0 -1" cutoff="50" '
        'exponent="2" diffuse="1.0 0.9 0.5" specular="0 0 0" active="false" castshadow="false"/>'
        # the push switch sits in its own box beside the lamp (on the cord), so that pressing it
        # keeps the hand clear of the lamp head and the bulb in the camera's view
        f'<geom name="switch_box" type="box" pos="{sx} {sy} {bx[2]}" '
        f'size="{bx[0]} {bx[1]} {bx[2]}" '
        'material="lampbody" class="prop" mass="0.3"/>'
        f'<geom name="lamp_cord" type="capsule" fromto="0 0.02 0.004 {sx} {sy - bx[1]} 0.004" '
        'size="0.003" material="lampbody" class="visual" mass="0.001"/>'
        f'<body name="switch" pos="{sx} {sy} {2 * bx[2] + sh}">'
        '<joint name="switch" type="slide" axis="0 0 1" range="-0.012 0" stiffness="300" '
        'damping="3" armature="0.01"/>'
        f'<geom name="switch" type="cylinder" size="{sr} {sh}" material="switch" class="prop" '
        'mass="0.02"/></body></body>'
    )


def _bottle() -> str:
    return (
        '<body name="bottle" pos="0.5 -0.15 0"><freejoint name="bottle"/>'
        '<geom name="bottle_body" type="cylinder" pos="0 0 0.07" size="0.03 0.07" '
        'material="bottle" class="prop" mass="0.25"/>'
        '<geom name="bottle_neck" type="cylinder" pos="0 0 0.165" size="0.013 0.025" '
        'material="bottle" class="prop" mass="0.02"/>'
        '<geom name="bottle_cap" type="cylinder" pos="0 0 0.195" size="0.014 0.006" '
        'rgba="0.9 0.9 0.9 1" class="prop" mass="0.005"/></body>'
    )


def _water() -> str:
    h = WATER_CELL / 2
    cells = []
    for i in range(WATER_GRID):
        for j in range(WATER_GRID):
            x = (i - (WATER_GRID - 1) / 2) * WATER_CELL
            y = (j - (WATER_GRID - 1) / 2) * WATER_CELL
            cells.append(
                f'<geom name="water_{i}_{j}" type="box" pos="{x:.4f} {y:.4f} 0.0008" '
                f'size="{h * 0.98:.4f} {h * 0.98:.4f} 0.0006" rgba="0.22 0.48 0.95 0.85" '
                'class="visual"/>'
            )
    # a mocap-free static body; its position is set through model.body_pos (saved with the state)
    return f'<body name="water" pos="0.5 0 0">{"".join(cells)}</body>'


OBJECTS: dict[str, tuple[str, ...]] = {
    "grasp_towel": ("towel",),
    "put_banana": ("banana", "bowl"),
    "turn_on_lamp": ("lamp",),
    "wipe_water": ("towel", "water", "bottle"),
}


def build_mjcf(
    objects: tuple[str, ...],
    tablecloth: tuple[float, float, float],
    timestep: float = 0.004,
    towel: str = "flex",
    shadows: bool = False,
    offsamples: int = 0,
) -> str:
    """The scene as an MJCF string.

    Args:
        objects: names among "towel", "banana", "bowl", "lamp", "bottle", "water".
        tablecloth: RGB in [0, 1] of the cloth on the table (changed at run time through the
            material "tablecloth").
        timestep: physics timestep in seconds.
        towel: "flex" (the world's towel: a deformable MuJoCo flex cloth, `ur5_table.cloth`)
            or "articulated" (rigid strips on hinges, a raised fold: the towel before
            2026-12-24).
        shadows: let the main light cast shadows (render cost).
        offsamples: multisample anti-aliasing samples of offscreen frames.

    Returns:
        MJCF text: arm joints "j1".."j6", finger joints "finger_left/right", the site "tcp",
        one body per object named as the object, the camera "front".
    """
    if towel not in TOWEL_KINDS:
        raise ValueError(f"towel must be one of {TOWEL_KINDS}, got {towel!r}")
    builders = {
        "towel": (lambda: _towel_articulated("") if towel == "articulated" else _towel_flex()),
        "banana": _banana,
        "bowl": _bowl,
        "lamp": _lamp,
        "bottle": _bottle,
        "water": _water,
    }
    bad = [o for o in objects if o not in builders]
    if bad:
        raise ValueError(f"unknown objects {bad}; choose from {tuple(builders)}")
    body = "".join(builders[o]() for o in objects)
    cx, cy = camera_axes()
    shadow = "true" if shadows else "false"
    return f"""<mujoco model="vlmpc_ur5_table">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep}" integrator="implicitfast" cone="elliptic" impratio="30"/>
  <visual>
    <global offwidth="640" offheight="640"/>
    <quality shadowsize="1024" offsamples="{offsamples}"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.3 0.3 0.3" specular="0 0 0"/>
  </visual>
  <default>
    <default class="visual"><geom contype="0" conaffinity="0"/></default>
    <default class="object"><geom contype="1" conaffinity="3" friction="0.8 0.01 0.0001"/></default>
    <default class="prop"><geom contype="1" conaffinity="3" friction="0.8 0.01 0.0001"/></default>
    <default class="robot"><geom contype="2" conaffinity="0" friction="0.8 0.01 0.0001"/></default>
    <default class="pad">
      <geom contype="2" conaffinity="0" condim="4" friction="1.5 0.005 0.0001"
            solref="0.01 1" solimp="0.95 0.99 0.001"/>
    </default>
  </default>
  <asset>
    <material name="tablecloth" rgba="{_rgb(tablecloth)} 1" specular="0.0"/>
    <material name="table" rgba="0.35 0.27 0.20 1"/>
    <material name="arm" rgba="0.72 0.74 0.78 1" specular="0.3"/>
    <material name="joint" rgba="0.20 0.32 0.55 1" specular="0.2"/>
    <material name="finger" rgba="0.15 0.15 0.17 1"/>
    <material name="towel" rgba="0.85 0.30 0.35 1"/>
    <material name="banana" rgba="0.96 0.83 0.18 1"/>
    <material name="bowl" rgba="0.92 0.92 0.95 1" specular="0.3"/>
    <material name="lampbody" rgba="0.18 0.18 0.20 1"/>
    <material name="shade" rgba="0.10 0.30 0.30 1"/>
    <material name="switch" rgba="0.85 0.12 0.10 1"/>
    <material name="bulb_off" rgba="0.45 0.45 0.42 1"/>
    <material name="bulb_on" rgba="1.0 0.95 0.55 1" emission="1.0"/>
    <material name="bottle" rgba="0.20 0.62 0.35 0.95" specular="0.4"/>
  </asset>
  <worldbody>
    <light name="sun" directional="true" pos="0.5 0 2" dir="-0.2 0 -1" castshadow="{shadow}"
           diffuse="0.55 0.55 0.55" specular="0 0 0"/>
    <geom name="floor" type="plane" pos="0 0 -0.75" size="3 3 0.01" rgba="0.25 0.25 0.27 1"
          contype="0" conaffinity="0"/>
    <geom name="table" type="box" pos="0.35 0 -0.03" size="0.75 0.6 0.025" material="table"
          contype="0" conaffinity="0"/>
    <geom name="tablecloth" type="box" pos="0.55 0 -0.0025" size="0.5 0.55 0.0025"
          material="tablecloth" contype="1" conaffinity="3" friction="0.8 0.01 0.0001"/>
    <geom name="pedestal" type="cylinder" pos="0 0 0.01" size="0.08 0.01" material="joint"
          class="visual"/>
    <camera name="front" pos="{CAMERA_POS[0]} {CAMERA_POS[1]} {CAMERA_POS[2]}"
            xyaxes="{cx[0]:.6f} {cx[1]:.6f} {cx[2]:.6f} {cy[0]:.6f} {cy[1]:.6f} {cy[2]:.6f}"
            fovy="{CAMERA_FOVY}"/>
    <body name="base" pos="0 0 0.02" quat="0 0 0 1">
      {_arm_xml()}
    </body>
    {body}
  </worldbody>
  <contact>
    <exclude body1="world" body2="link1"/>
  </contact>
  <actuator>
    {
        "".join(
            f'<position name="j{n}" joint="j{n}" kp="20000" kv="300" '
            f'forcerange="-{150 if n <= 3 else 28} {150 if n <= 3 else 28}"/>'
            for n in range(1, 7)
        )
    }
    {
        "".join(
            f'<position name="finger_{side}" joint="finger_{side}" kp="2000" '
            f'ctrlrange="{-FINGER_PUSH} {FINGER_OPEN}" forcerange="-{GRIP_FORCE} {GRIP_FORCE}"/>'
            for side in ("left", "right")
        )
    }
  </actuator>
</mujoco>
"""
