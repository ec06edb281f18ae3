"""The UR5 tabletop's deformable towel (``towel="flex"``): pinched by friction, wiped by contact."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco as mj
import numpy as np
import pytest

from vlmpc.worlds.ur5_table.cloth import cloth_height, vertices
from vlmpc.worlds.ur5_table.env import UR5TableEnv
from vlmpc.worlds.ur5_table.scene import FLEX_GRID, TABLECLOTHS, TCP_ABOVE_TIPS, build_mjcf
from vlmpc.worlds.ur5_table.solvers import run_solver
from vlmpc.worlds.ur5_table.view import geoms_by_entity

CLOSED_STILL = np.array([0.0, 0.0, 0.0, -1.0])


def _env(task: str, boxes: bool = False) -> UR5TableEnv:
    env = UR5TableEnv(task, boxes=boxes, towel="flex")
    env.render_enabled = boxes
    return env


def _move_to(env: UR5TableEnv, target: np.ndarray, grip: float, steps: int = 20) -> None:
    for _ in range(steps):
        err = (np.asarray(target) - env.positions()["end_effector"]) / 0.03
        env.step(np.concatenate([np.clip(err, -1.0, 1.0), [grip]]))


def _pinch_and_lift(env: UR5TableEnv, tips_above_table: float) -> None:
    towel = env.positions()["towel"]
    _move_to(env, np.array([towel[0], towel[1], 0.08]), 1.0)
    _move_to(env, np.array([towel[0], towel[1], tips_above_table + TCP_ABOVE_TIPS]), 1.0)
    for _ in range(2):
        env.step(CLOSED_STILL)
    _move_to(env, np.array([towel[0], towel[1], 0.17]), -1.0, steps=10)


def _pinched(task: str) -> UR5TableEnv:
    """The env of ``task`` from seed 0 with its cloth pinched at the table and lifted."""
    env = _env(task)
    env.reset(seed=0)
    _pinch_and_lift(env, 0.002)
    assert env.held() == "towel"
    return env


def test_the_flex_towel_is_a_cloth_of_vertices_with_no_weld():
    model = mj.MjModel.from_xml_string(build_mjcf(("towel",), TABLECLOTHS["grey"], towel="flex"))
    assert model.nflex == 1 and model.flex_vertnum[0] == FLEX_GRID[0] * FLEX_GRID[1]
    assert model.neq == 0 or (model.eq_type != mj.mjtEq.mjEQ_WELD).all()
    with pytest.raises(ValueError, match="towel must be one of"):
        UR5TableEnv("grasp_towel", towel="silk")


def test_the_start_lays_the_cloth_flat_where_the_draw_puts_it():
    env = _env("grasp_towel")
    for seed in (0, 1):
        env.reset(seed=seed)
        v = vertices(env.data, env._parts.contacts.cloth)
        assert v[:, 2].max() < 0.008  # flat on the table
        span = v[:, :2].max(axis=0) - v[:, :2].min(axis=0)
        assert 0.12 < span.max() < 0.2
        assert env.held() is None
    env.close()


def test_the_cloth_is_boxed_from_its_own_pixels():
    env = _env("grasp_towel", boxes=True)
    env.reset(seed=0)
    assert geoms_by_entity(env.model, ("towel",))["towel"].tolist() == [env.model.ngeom]
    box = env.boxes()["towel"]
    cover = env.coverage("towel")
    rows, cols = np.nonzero(cover)
    assert rows.size > 20
    assert (box.x1, box.y1, box.x2, box.y2) == (
        cols.min(),
        rows.min(),
        cols.max() + 1,
        rows.max() + 1,
    )
    env.close()


def test_jaws_closed_at_the_table_pinch_and_lift_the_cloth():
    env = _pinched("grasp_towel")
    cloth = env._parts.contacts.cloth
    assert cloth_height(env.data, cloth) > 0.12
    assert vertices(env.data, cloth)[:, 2].min() > 0.02  # hanging clear of the table
    env.close()


def test_jaws_closed_two_centimetres_up_leave_the_cloth_on_the_table():
    env = _env("grasp_towel")
    env.reset(seed=0)
    _pinch_and_lift(env, 0.02)
    assert env.held() is None
    assert cloth_height(env.data, env._parts.contacts.cloth) < 0.02
    env.close()


def test_a_swinging_cloth_is_no_success_until_it_hangs_still():
    env = _pinched("grasp_towel")
    for _ in range(30):  # let it come to rest: success
        if env.step(CLOSED_STILL).success:
            break
    assert env.is_success()
    cloth = env._parts.contacts.cloth
    env.data.qvel[cloth.dof[:, 1]] = 0.8  # a shove sideways
    out = env.step(CLOSED_STILL)
    assert not out.success and env.table.settled < 0
    env.close()


def test_the_cloth_wipes_what_it_is_dragged_over_not_what_it_passes_above():
    env = _pinched("wipe_water")
    water = env.positions()["water"]
    for dy in (-0.06, 0.06, -0.06):  # 12 cm up: the hanging cloth clears the table
        _move_to(env, np.array([water[0] - 0.03, water[1] + dy, 0.17]), -1.0, steps=6)
    assert env.wiped_fraction() == 0.0
    _move_to(env, np.array([water[0] - 0.03, water[1] - 0.09, 0.015]), -1.0, steps=8)
    _move_to(env, np.array([water[0] - 0.03, water[1] + 0.09, 0.015]), -1.0, steps=8)
    assert env.held() == "towel"
    assert 0.0 < env.wiped_fraction() < 1.0  # a band along the drag, not the whole patch
    env.close()


def test_a_state_with_the_cloth_round_trips():
    env = _env("grasp_towel")
    env.reset(seed=2)
    _pinch_and_lift(env, 0.002)
    state = env.get_state()
    after = [env.step(CLOSED_STILL).observation.state for _ in range(2)]
    env.set_state(state)
    again = [env.step(CLOSED_STILL).observation.state for _ in range(2)]
    np.testing.assert_array_equal(after[-1], again[-1])
    env.close()


@pytest.mark.parametrize("task", ["grasp_towel", "wipe_water"])
def test_the_scripted_solver_handles_the_cloth(task):
    env = _env(task)
    ok, steps = run_solver(env, seed=0, max_steps=60)
    assert ok, f"{task} with the flex towel: no success in {steps} steps"
    env.close()
