"""Two-stage training across action spaces: RoboDesk's 5 axes re-mapped onto the board's 2."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from vlmpc.cli import main
from vlmpc.data.episodes import Episode, EpisodeStore
from vlmpc.prediction.checkpoint import load_checkpoint, save_checkpoint
from vlmpc.prediction.dmvfn_act import DMVFNAct, DMVFNActConfig
from vlmpc.prediction.normalization import ActionNorm
from vlmpc.prediction.transfer import action_mapping, grow, remap_actions

DESK = ("dx", "dy", "dz", "wrist", "grip")
BOARD = ("dx", "dy")


def _model(dim: int = 5, size: int = 32, full_res: int = 0) -> DMVFNAct:
    torch.manual_seed(0)
    config = DMVFNActConfig(action_dim=dim, image_size=size, width=0.2, rgb_full_res_width=full_res)
    model = DMVFNAct(config)
    with torch.no_grad():  # FiLM and the RGB head start at zero: make them matter
        for p in model.parameters():
            p.add_(0.05 * torch.randn_like(p))
    return model.eval()


def test_mapping_is_by_name() -> None:
    assert action_mapping(DESK, BOARD) == {"dx": "dx", "dy": "dy"}
    assert action_mapping(DESK, ("dy", "spin")) == {"dy": "dy", "spin": None}
    with pytest.raises(ValueError, match="distinct"):
        action_mapping(DESK, ("dx", "dx"))


@pytest.mark.parametrize("full_res", [0, 8])
def test_remapped_network_equals_the_source_with_padded_actions(full_res: int) -> None:
    source = _model(full_res=full_res)
    target, mapping = remap_actions(source, DESK, BOARD)
    assert target.config.action_dim == 2 and mapping == {"dx": "dx", "dy": "dy"}
    g = torch.Generator().manual_seed(1)
    prev, cur = torch.rand(3, 3, 32, 32, generator=g), torch.rand(3, 3, 32, 32, generator=g)
    board = torch.rand(3, 3, 2, generator=g) * 2 - 1  # (B, 3 slots, 2) normalised
    padded = torch.zeros(3, 3, 5)
    padded[..., :2] = board  # dx, dy in RoboDesk's dx, dy slots; dz, wrist, grip = 0
    with torch.no_grad():
        want = source(prev, cur, padded).final
        got = target(prev, cur, board).final
        other = source(prev, cur, torch.roll(padded, 1, dims=-1)).final
    torch.testing.assert_close(got, want, atol=1e-5, rtol=1e-4)
    assert (other - want).abs().max() > 1e-4  # the actions do matter


def test_unmatched_axes_start_at_zero_and_nothing_shared_is_refused() -> None:
    source = _model()
    target, mapping = remap_actions(source, DESK, ("dy", "spin"), image_size=48)
    assert mapping["spin"] is None and target.config.image_size == 48
    film = target.blocks[0].film
    assert film is not None
    assert torch.all(film.weight[:, 1] == 0) and torch.all(film.weight[:, 3] == 0)  # spin slots
    assert torch.equal(film.weight[:, 0], source.blocks[0].film.weight[:, 1])  # type: ignore[union-attr]
    with pytest.raises(ValueError, match="nothing to transfer"):
        remap_actions(source, DESK, ("spin",))
    with pytest.raises(ValueError, match="source_names"):
        remap_actions(source, BOARD, BOARD)


def _board_store(root: Path, episodes: int = 3) -> None:
    rng = np.random.default_rng(0)
    store = EpisodeStore(
        root,
        {
            "world": "board",
            "image_size": 32,
            "action_names": list(BOARD),
            "action_low": [-0.1, -0.1],
            "action_high": [0.1, 0.1],
        },
    )
    for i in range(episodes):
        store.write(
            i,
            Episode(
                frames=rng.integers(0, 255, (5, 32, 32, 3), dtype=np.uint8),
                actions=rng.uniform(-0.1, 0.1, (4, 2)).astype(np.float32),
                states=np.zeros((5, 3)),
                task="block_to_area",
                seed=i,
                policy="random_ar1",
                action_names=BOARD,
            ),
        )


def test_grown_network_starts_where_the_source_was() -> None:
    source = _model()
    grown = grow(source, rgb_full_res_width=8)
    assert grown.config.rgb_full_res_width == 8
    assert grown.num_parameters() > source.num_parameters()
    gen = torch.Generator().manual_seed(1)
    prev, cur = torch.rand(2, 3, 32, 32, generator=gen), torch.rand(2, 3, 32, 32, generator=gen)
    acts = torch.rand(2, 3, 5, generator=gen) * 2 - 1
    with torch.no_grad():
        assert torch.allclose(grown(prev, cur, acts).final, source(prev, cur, acts).final)
    with pytest.raises(ValueError, match="only add layers"):
        grow(source, width=0.3)


def test_train_init_from_a_robodesk_checkpoint_loads_with_the_mapping(tmp_path: Path) -> None:
    desk = tmp_path / "desk"
    save_checkpoint(desk, _model(), ActionNorm((0.0,) * 5, (1.0,) * 5, names=DESK), step=7)
    _board_store(tmp_path / "board")
    out = tmp_path / "adapted"
    code = main(
        ["train", "--data", str(tmp_path / "board"), "--init", str(desk), "--out", str(out),
         "--steps", "1", "--batch", "2", "--warmup", "1", "--val-fraction", "0", "--threads", "1",
         "--no-progress"]
    )  # fmt: skip
    assert code == 0
    ckpt = load_checkpoint(out)
    assert ckpt.config.action_dim == 2 and ckpt.action_norm.names == BOARD
    assert ckpt.action_norm.scale == pytest.approx((0.1, 0.1))  # the board's own bounds
    assert ckpt.meta["action_mapping"] == {"dx": "dx", "dy": "dy"}
    assert json.loads((out / "config.json").read_text())["meta"]["init"] == str(desk)


def test_train_init_grows_the_network_by_the_full_resolution_stage(tmp_path: Path) -> None:
    board = tmp_path / "board"
    _board_store(board)
    source = tmp_path / "source"
    save_checkpoint(source, _model(dim=2), ActionNorm((0.0,) * 2, (0.1,) * 2, names=BOARD), step=3)
    out = tmp_path / "grown"
    code = main(
        ["train", "--data", str(board), "--init", str(source), "--rgb-full-res-width", "8",
         "--out", str(out), "--steps", "1", "--batch", "2", "--warmup", "1", "--val-fraction",
         "0", "--threads", "1", "--no-progress"]
    )  # fmt: skip
    assert code == 0
    assert load_checkpoint(out).config.rgb_full_res_width == 8
