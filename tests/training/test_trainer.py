import json
import os
import signal

import numpy as np
import pytest
import torch
from square_world import square_episode

from vlmpc.data.windows import WindowSet
from vlmpc.prediction.checkpoint import load_checkpoint
from vlmpc.prediction.dmvfn_act import DMVFNAct, DMVFNActConfig
from vlmpc.prediction.metrics import psnr
from vlmpc.prediction.normalization import ActionNorm
from vlmpc.training.batches import BatchMix
from vlmpc.training.losses import LossConfig
from vlmpc.training.trainer import TrainConfig, Trainer

MODEL = DMVFNActConfig(action_dim=2, image_size=16, width=0.1, rgb_head_width=8)
NORM = ActionNorm.from_bounds([-1, -1], [1, 1], ("dx", "dy"))


def _episodes(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    return [square_episode(rng) for _ in range(n)]


def _trainer(tmp_path, horizon: int = 1, seed_model: int = 0, **kwargs) -> Trainer:
    torch.manual_seed(seed_model)
    options = {"steps": 6, "batch": 4, "warmup": 2, "ckpt_every": 3, "log_every": 1, "val_every": 3}
    options.update(kwargs)
    cfg = TrainConfig(out=tmp_path / "run", multistep=horizon, **options)
    train = WindowSet(_episodes(3), horizon=horizon)
    val = WindowSet(_episodes(1, seed=9))
    return Trainer(DMVFNAct(MODEL), NORM, train, val, cfg)


def test_overfits_a_tiny_batch(tmp_path) -> None:
    trainer = _trainer(tmp_path, steps=30, lr=5e-3, warmup=3, val_every=1000, ckpt_every=1000)
    fixed = trainer.train_set.gather(np.arange(4))
    trainer.train_set.sample = lambda batch_size, rng: fixed  # type: ignore[method-assign]
    prev, cur, past, future, targets = fixed.to_torch()
    before = float(psnr(cur, targets[:, 0]).mean())  # copy-last-frame
    trainer.run()
    trainer.model.eval()
    with torch.no_grad():
        acts = torch.cat((NORM.normalize(past), NORM.normalize(future)), 1)
        pred = trainer.model(prev, cur, acts).final
    after = float(psnr(pred, targets[:, 0]).mean())
    assert after > before + 3.0, (before, after)


def test_checkpoints_logs_and_best(tmp_path) -> None:
    result = _trainer(tmp_path).run()
    out = tmp_path / "run"
    assert result.step == 6 and not result.interrupted
    ck = load_checkpoint(out)
    assert ck.step == 6 and ck.config == MODEL and ck.action_norm == NORM
    assert (out / "best" / "model.safetensors").is_file()
    lines = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    assert [r["step"] for r in lines if "loss" in r] == [1, 2, 3, 4, 5, 6]
    assert any(r.get("split") == "val" and "val_psnr_copy" in r for r in lines)


def test_resume_reproduces_an_uninterrupted_run(tmp_path) -> None:
    straight = _trainer(tmp_path / "a")
    straight.run()
    first = _trainer(tmp_path / "b")

    def stop_at_3(step, total, info):
        if step == 3:
            os.kill(os.getpid(), signal.SIGINT)

    first.progress = stop_at_3
    assert first.run().interrupted
    again = _trainer(tmp_path / "b", seed_model=5)  # different init: must be overwritten
    assert again.try_resume() and again.state.step == 3
    again.run()
    for (k, v), (_, w) in zip(
        straight.model.state_dict().items(), again.model.state_dict().items(), strict=True
    ):
        assert torch.allclose(v, w, atol=1e-6), k


def test_signal_saves_and_stops(tmp_path) -> None:
    def progress(step, total, info):
        if step == 2:
            os.kill(os.getpid(), signal.SIGTERM)

    trainer = _trainer(tmp_path, steps=50, ckpt_every=1000, val_every=1000)
    trainer.progress = progress
    result = trainer.run()
    assert result.interrupted and result.step == 2
    assert load_checkpoint(tmp_path / "run").step == 2


def test_multistep_and_router_train(tmp_path) -> None:
    trainer = _trainer(tmp_path, horizon=3, steps=2)
    assert trainer.run().step == 2
    torch.manual_seed(0)
    cfg = TrainConfig(out=tmp_path / "r", steps=2, batch=2, val_every=1000)
    router = DMVFNActConfig(action_dim=2, image_size=16, width=0.1, use_router=True)
    t = Trainer(DMVFNAct(router), NORM, WindowSet(_episodes(1)), None, cfg)
    assert t.run().step == 2


def test_time_budget_stops(tmp_path) -> None:
    trainer = _trainer(tmp_path, steps=None, minutes=0.02, val_every=1000, ckpt_every=1000)
    result = trainer.run()
    assert result.step >= 1 and trainer.state.elapsed_s >= 0.02 * 60


def test_mismatched_data_is_rejected(tmp_path) -> None:
    cfg = TrainConfig(out=tmp_path / "x", steps=1)
    with pytest.raises(ValueError, match="horizon"):
        Trainer(DMVFNAct(MODEL), NORM, WindowSet(_episodes(1), horizon=2), None, cfg)
    other = DMVFNActConfig(action_dim=3, image_size=16, width=0.1)
    with pytest.raises(ValueError, match="action axes"):
        Trainer(DMVFNAct(other), NORM, WindowSet(_episodes(1)), None, cfg)
    with pytest.raises(ValueError, match="exactly one"):
        TrainConfig(out=tmp_path, steps=1, minutes=1.0)


def test_effector_weight_trains_with_boxes_and_refuses_without(tmp_path) -> None:
    eps = _episodes(3)
    boxes = [np.tile([4.0, 4.0, 12.0, 12.0], (e.frames.shape[0], 1)) for e in eps]
    cfg = TrainConfig(
        out=tmp_path / "run",
        steps=3,
        batch=4,
        warmup=1,
        ckpt_every=3,
        log_every=1,
        loss=LossConfig(effector_weight=1.0),
    )
    torch.manual_seed(0)
    with pytest.raises(ValueError, match="built with boxes"):
        Trainer(DMVFNAct(MODEL), NORM, WindowSet(eps), None, cfg)
    val = WindowSet(_episodes(1, seed=9), boxes=boxes[:1])
    trainer = Trainer(DMVFNAct(MODEL), NORM, WindowSet(eps, boxes=boxes), val, cfg)
    result = trainer.run()
    assert result.step == 3
    ratio = trainer.validate()["val_effector_ratio"]
    assert 0 < ratio < 10  # error / true change inside the box, copy-last = 1
    lines = [
        json.loads(line) for line in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()
    ]
    assert all(r["effector_l1"] > 0 for r in lines if "loss" in r)


def test_event_and_still_windows_reach_the_loss(tmp_path) -> None:
    episodes = _episodes(3)
    events = [np.zeros((9, 16, 16), bool) for _ in episodes]
    events[0][4, 3:6, 3:6] = True
    train = WindowSet(episodes, horizon=1, events=events)
    loss = LossConfig(event_weight=2.0)
    mix = BatchMix(still_fraction=0.25, event_fraction=0.25)
    options = {"steps": 3, "batch": 4, "warmup": 1, "log_every": 1}
    cfg = TrainConfig(out=tmp_path / "run", loss=loss, mix=mix, **options)
    Trainer(DMVFNAct(MODEL), NORM, train, None, cfg).run()
    lines = [json.loads(x) for x in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert all(r["event_l1"] > 0 for r in lines if "loss" in r)  # one event window a batch
    with pytest.raises(ValueError, match="event_weight > 0 needs a train_set built with events"):
        Trainer(DMVFNAct(MODEL), NORM, WindowSet(episodes), None, cfg)
