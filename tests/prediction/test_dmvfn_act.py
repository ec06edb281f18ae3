import pytest
import torch

from vlmpc.prediction.dmvfn_act import DMVFNAct, DMVFNActConfig, block_loss_weights

SMALL = {"image_size": 32, "width": 0.25, "rgb_head_width": 8}


def _inputs(batch: int, cfg: DMVFNActConfig, seed: int = 0):
    gen = torch.Generator().manual_seed(seed)
    size = cfg.image_size
    prev = torch.rand(batch, 3, size, size, generator=gen)
    cur = torch.rand(batch, 3, size, size, generator=gen)
    acts = torch.rand(batch, 3, cfg.action_dim, generator=gen) * 2 - 1
    return prev, cur, acts


@pytest.mark.parametrize(
    "switches",
    [
        {"film": False, "rgb_head": False},
        {"film": True, "rgb_head": True},
        {"use_router": True},
        {"rgb_full_res_width": 8},
    ],
)
def test_shapes_and_range(switches: dict) -> None:
    cfg = DMVFNActConfig(**SMALL, **switches)
    model = DMVFNAct(cfg)
    prev, cur, acts = _inputs(3, cfg)
    out = model(prev, cur, acts, return_blocks=True)
    assert out.final.shape == (3, 3, 32, 32)
    assert len(out.blocks) == 9
    assert all(b.shape == (3, 3, 32, 32) for b in out.blocks)
    assert float(out.final.detach().min()) >= 0.0 and float(out.final.detach().max()) <= 1.0
    if cfg.use_router:
        assert out.gates is not None and out.gates.shape == (3, 9)


def test_full_width_matches_reference_size() -> None:
    model = DMVFNAct(DMVFNActConfig(film=False, rgb_head=False, action_dim=5))
    # REFERENCE: 3.56 M parameters for DMVFN; the action planes add a few input channels.
    assert 3.5e6 < model.num_parameters() < 3.7e6
    assert DMVFNActConfig(width=0.5).widths == (80, 80, 80, 40, 40, 40, 24, 24, 24)


def test_actions_change_the_prediction() -> None:
    cfg = DMVFNActConfig(**SMALL, film=False, rgb_head=False)
    torch.manual_seed(0)
    model = DMVFNAct(cfg).eval()
    prev, cur, acts = _inputs(2, cfg)
    with torch.no_grad():
        a = model(prev, cur, acts).final
        b = model(prev, cur, -acts).final
    assert float((a - b).abs().max()) > 1e-4


def test_wrong_action_count_is_rejected() -> None:
    cfg = DMVFNActConfig(**SMALL)
    model = DMVFNAct(cfg)
    prev, cur, _ = _inputs(1, cfg)
    with pytest.raises(ValueError, match="3 x action_dim"):
        model(prev, cur, torch.zeros(1, 3, cfg.action_dim + 1))


def test_router_gates_are_per_sample_at_inference() -> None:
    cfg = DMVFNActConfig(**SMALL, use_router=True)
    model = DMVFNAct(cfg).eval()
    prev, cur, acts = _inputs(4, cfg, seed=3)
    with torch.no_grad():
        batch = model(prev, cur, acts).final
        parts = [model(prev[i : i + 1], cur[i : i + 1], acts[i : i + 1]).final for i in range(4)]
        single = torch.cat(parts)
    assert torch.allclose(batch, single, atol=1e-5)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"width": 0.0}, "width"),
        ({"image_size": 40}, "image_size"),
        ({"action_dim": 0}, "action_dim"),
        ({"scales": (4, 3)}, "base_widths|scales"),
        ({"rgb_full_res_width": 2}, "rgb_full_res_width"),
        ({"rgb_full_res_width": 8, "rgb_head": False}, "needs rgb_head"),
    ],
)
def test_config_validation(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        DMVFNActConfig(**kwargs)


def test_config_round_trip_and_loss_weights() -> None:
    cfg = DMVFNActConfig(**SMALL, use_router=True)
    assert DMVFNActConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ValueError, match="unknown"):
        DMVFNActConfig.from_dict({**cfg.to_dict(), "bogus": 1})
    w = block_loss_weights(9)
    assert w[-1] == 1.0 and abs(w[0] - 0.8**8) < 1e-12


def test_full_resolution_stage_can_change_single_pixels() -> None:
    """The H/2 head draws 2 x 2-correlated corrections; the full-res stage acts per pixel."""
    cfg = DMVFNActConfig(**SMALL, rgb_full_res_width=8)
    torch.manual_seed(0)
    model = DMVFNAct(cfg).eval()
    assert model.rgb is not None and model.rgb.full is not None
    prev, cur, acts = _inputs(1, cfg)
    with torch.no_grad():
        before = model(prev, cur, acts).final
        for p in model.rgb.full.parameters():
            p.add_(0.1 * torch.randn_like(p))
        after = model(prev, cur, acts).final
    assert float((after - before).abs().max()) > 1e-3
