"""RoboDesk's sight table: what the synthetic VLM reads from the instructions, and that it works."""

from __future__ import annotations

import numpy as np
import pytest

from vlmpc.worlds.robodesk.sight import BESIDE, read

pytest.importorskip("mujoco")


@pytest.mark.parametrize("task", ["flat_block_off_table", "upright_block_off_table"])
def test_the_block_stages_come_beside_lower_then_push(task: str) -> None:
    block = task.removesuffix("_off_table")
    stages = read(task, f"push the {block.replace('_', ' ')} off the table").stages
    assert [s.entity for s in stages] == [block] * 3
    assert [s.height for s in stages] == ["hold", "down", "hold"]  # no drag along the desk
    assert stages[0].offset == stages[1].offset == BESIDE and BESIDE[0] < 0  # its left side
    assert stages[2].offset[0] > 0 and stages[2].advance == "never"  # then right, to the end


def test_the_perfect_direction_alone_pushes_the_flat_block_off() -> None:
    """Tuning instance 2: the earlier table (beside at 1.5 widths on the block's centre row,
    pressing down all the way) left the block on the desk; this one pushes it off in 15 steps,
    the hand on the block's row (within 8 cm in y) while it pushes."""
    pytest.importorskip("robodesk")
    from vlmpc.control import run_episode
    from vlmpc.evaluation.compose import build_episode
    from vlmpc.evaluation.options import EpisodeConfig

    config = EpisodeConfig(
        env="robodesk",
        task="flat_block_off_table",
        instance=2,
        seed=1,
        vlm="synthetic:perfect",
        method="vlm-direction",
        predictor="dmvfn",
    )
    episode = build_episode(config)
    rows: list[float] = []

    def on_step(_: object) -> None:
        where = episode.env.observe().privileged.positions
        if where["flat_block"][0] > 0.42:  # moved right of where it lay (x 0.37): pushed
            rows.append(abs(float(where["end_effector"][1] - where["flat_block"][1])))

    try:
        result = run_episode(
            episode.env,
            episode.planner,
            episode.task,
            episode.vlm,
            15,
            rng=episode.rng(),
            state=episode.reset_state,
            on_step=on_step,
        )
    finally:
        episode.close()
    assert result.success
    assert rows and float(np.median(rows)) < 0.08
