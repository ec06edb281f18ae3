"""The UR5 tabletop's task state: its vector layout, and helpers that own nothing of the env's."""

from __future__ import annotations

import ast
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco as mj
import numpy as np
import pytest

import vlmpc.worlds.ur5_table as package
from vlmpc.worlds.ur5_table.env import UR5TableEnv
from vlmpc.worlds.ur5_table.mechanics import GRASPABLE
from vlmpc.worlds.ur5_table.parts import find_parts
from vlmpc.worlds.ur5_table.state import EXTRA, STATE_SPEC, pack_state, unpack_state
from vlmpc.worlds.ur5_table.table_state import N_CELLS, TableState

SOURCES = sorted(Path(package.__file__).parent.glob("*.py"))


def test_a_task_state_survives_its_vector() -> None:
    env = UR5TableEnv("wipe_water")
    env.reset(seed=2)
    table = TableState(
        tool_target=np.array([0.5, -0.1, 0.07]),
        grip_open=False,
        attached=GRASPABLE.index("towel"),
        settled=0.3,
        lamp_on=True,
        wiped=np.arange(N_CELLS) % 3 == 0,
    )
    state = pack_state(env.model, env.data, table, "brown", water=True)
    size = mj.mj_stateSize(env.model, STATE_SPEC)
    assert state.shape == (size + EXTRA,) and state.dtype == np.float64
    back, cloth = unpack_state(env.model, env.data, state, water=True)
    assert cloth == "brown"
    assert back.grip_open is False and back.attached == table.attached and back.lamp_on is True
    assert back.settled == table.settled
    for name in ("tool_target", "wiped"):
        assert np.array_equal(getattr(back, name), getattr(table, name))
    env.close()


def test_the_env_shows_a_restored_task_state() -> None:
    env = UR5TableEnv("wipe_water")
    env.reset(seed=3)
    state = env.get_state()
    state[-N_CELLS:] = 1.0
    env.set_state(state)
    assert env.wiped.all() and env.wiped_fraction() == 1.0
    cells = find_parts(env.model, env.objects).cells
    assert (env.model.geom_rgba[cells, 3] == 0.0).all()  # every wiped cell hidden
    with pytest.raises(ValueError, match=r"state must have shape \("):
        unpack_state(env.model, env.data, state[:-1], water=True)
    env.close()


def test_a_fresh_task_state_is_the_start_of_a_reset() -> None:
    fresh = TableState()
    assert fresh.grip_open and fresh.attached == -1 and not fresh.lamp_on and fresh.settled < 0
    assert fresh.wiped.shape == (N_CELLS,) and not fresh.wiped.any()
    assert fresh.tool_target is not TableState().tool_target  # no state shared between two


def _private_reads(path: Path) -> list[str]:
    """``x._name`` where ``x`` is not ``self``: another object's private state."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Attribute) and node.attr.startswith("_"):
            if node.attr.startswith("__") or (
                isinstance(node.value, ast.Name) and node.value.id in ("self", "cls")
            ):
                continue
            out.append(f"{path.name}:{node.lineno} {ast.unparse(node)}")
    return out


def test_no_module_of_the_world_touches_another_objects_private_state() -> None:
    assert [hit for p in SOURCES for hit in _private_reads(p)] == []


def _imports(path: Path) -> set[str]:
    """Every module ``path`` imports, at any depth (under TYPE_CHECKING too)."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
    return found


def test_the_env_is_imported_only_by_what_builds_one() -> None:
    env_module = "vlmpc.worlds.ur5_table.env"
    users = {p.name for p in SOURCES if env_module in _imports(p)}
    assert users == {"__init__.py", "goals.py"}  # the helpers take what they need instead
