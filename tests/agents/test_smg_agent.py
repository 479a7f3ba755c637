"""SMG composed onto the pixel SAC agent: its views before the SAC step, its objective stepped apart (the shared
encoder included, gradients clipped), the mask-ratio schedule, the GMM swap, and checkpoints."""

from pathlib import Path

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded

from torchrl_pqda.agents import PixelSAC, SACConfig, add_smg
from torchrl_pqda.data import BackgroundSource
from torchrl_pqda.runner.checkpoint import load_agent, save_agent_checkpoint
from torchrl_pqda.runner.config import compose

SPEC = Bounded(-1, 1, shape=(2,))
S, N = 28, 4  # small frames: the decoders' cost grows with the image
VIEWS = {"pixels": "feature", "pixels_smg": "feature_aug"}
ROOT = Path(__file__).resolve().parents[2]


def images(seed=0):
    g = torch.Generator().manual_seed(seed)
    return BackgroundSource(torch.randint(0, 256, (6, 3, S, S), dtype=torch.uint8, generator=g))


def agent(consistency="q_orig", **kw):
    torch.manual_seed(0)
    a = PixelSAC(SPEC, 9, S, SACConfig(hidden_dim=32, encoder_layers=2, num_filters=8, feature_dim=16,
                                        consistency=consistency, views=VIEWS))
    kw = {"background": images(), "hidden_dim": 32, "seed": 0, **kw}
    return a, add_smg(a, **kw)


def batch(seed=0, mask=False):
    g = torch.Generator().manual_seed(seed)
    pix = lambda: torch.randint(0, 256, (N, 9, S, S), dtype=torch.uint8, generator=g)
    td = TensorDict(pixels=pix(), pixels_overlay=pix(), action=torch.rand(N, 2, generator=g) * 2 - 1,
                    next=TensorDict(pixels=pix(), reward=torch.rand(N, 1, generator=g),
                                    done=torch.zeros(N, 1, dtype=torch.bool),
                                    terminated=torch.zeros(N, 1, dtype=torch.bool), batch_size=[N]),
                    batch_size=[N])
    if mask:
        td["mask"] = (torch.rand(N, 3, S, S, generator=g) < 0.3).to(torch.uint8)
    return td


def test_smg_optimiser_holds_the_separated_models_and_the_shared_encoder():
    a, loss = agent()
    assert loss.model.fore_encoder is a.encoder.module
    held = {id(p) for g in a.optimizers["smg_optim"].param_groups for p in g["params"]}
    assert {id(p) for p in loss.model.parameters()} == held  # the reference's aux_optimizer(predictor.parameters())
    assert {id(p) for p in a.encoder.parameters()} <= held
    assert a.optimizers["smg_optim"].defaults["lr"] == 1e-3 and a.optimizers["smg_optim"].defaults["betas"] == (0.9,
                                                                                                             0.999)
    # listed once: the views hold the model's mask function, not the model
    assert not any(n.startswith("update_views") for n, _ in a.named_parameters())


def test_smg_terms_stay_out_of_the_critic_objective_and_run_after_the_step():
    a, _ = agent(every=1, mask_warmup=0)
    td = batch()
    out = a.losses(td.clone(), update=1)
    assert "loss_q_orig" in out and not any(k in out for k in ("loss_recon", "loss_back", "loss_fore"))
    metrics = a.update(td)
    assert {"loss_recon", "loss_mask", "loss_back", "loss_action", "loss_fore", "loss_q_orig"} <= set(metrics)
    # the views were written before the SAC step, from the learned mask
    assert td["smg_mask"].dtype == torch.float32 and td["smg_mask"].shape == (N, 3, S, S)
    chosen = td["pixels_smg"]
    assert chosen is td["pixels_attrib"] or chosen is td["pixels_overlay"]


def test_separate_step_moves_the_encoder_and_the_models_not_the_critic_and_clips():
    a, _loss = agent(every=1, max_grad_norm=1e-3)
    td = batch()
    a._losses(td, 1)  # writes the views, as an update does before its step
    before = {n: p.detach().clone() for n, p in a.named_parameters()}
    a.step_separate(td, 1)
    moved = {n for n, p in a.named_parameters() if not torch.equal(p, before[n])}
    assert any(n.startswith("encoder.") for n in moved) and any(".back_decoder." in n for n in moved)
    assert not any(n.startswith(("loss.qvalue", "loss.actor")) for n in moved)
    grads = [p.grad for g in a.optimizers["smg_optim"].param_groups for p in g["params"] if p.grad is not None]
    assert torch.linalg.vector_norm(torch.stack([torch.linalg.vector_norm(g) for g in grads])) <= 1e-3 * 1.0001


@torch.no_grad()
def test_mask_ratio_term_joins_after_the_warmup_updates_and_the_count_is_saved():
    a, _ = agent(every=2, mask_warmup=4)  # runs at updates 2, 4, 6: the mask term from update 6 on
    td = a.update_views["smg"](batch())
    term = a.auxiliaries["smg"]
    seen = [("loss_mask" in term(td)) for _ in range(3)]
    assert seen == [False, False, True]
    assert int(a.state_dict()["auxiliaries.smg.runs"]) == 3


@torch.no_grad()
def test_buffer_mask_replaces_the_learned_one_in_the_view():
    a, loss = agent(mask="buffer", attrib_prob=1.0)
    assert not loss.model.learn_mask and "loss_mask" not in loss.out_keys
    td = batch(mask=True)
    a.update_views["smg"](td)
    assert "smg_mask" not in td
    fg = td["mask"].bool().repeat_interleave(3, dim=1)
    assert torch.equal(td["pixels_smg"][fg], td["pixels"][fg])  # the stored foreground is kept
    assert torch.equal(td["pixels_smg"][~fg], td["smg_background"][~fg])  # the rest is the image


def test_bad_arguments_raise():
    with pytest.raises(ValueError, match="mask"):
        agent(mask="gt")
    with pytest.raises(ValueError, match="attrib_prob"):
        agent(attrib_prob=1.5)
    torch.manual_seed(0)
    plain = PixelSAC(SPEC, 9, S, SACConfig(hidden_dim=32, encoder_layers=2, consistency="q_orig"))
    with pytest.raises(ValueError, match="pixels_smg"):
        add_smg(plain, background=images())


@pytest.mark.parametrize("preset", ["smg", "smg_gmm"])
def test_checkpoint_rebuilds_the_smg_agent(preset, tmp_path):
    cfg = compose(f"algo={preset}", "budget=smoke", "augment.pool_size=8")
    from omegaconf import OmegaConf

    from torchrl_pqda.runner.factories import make_agent, make_train_env

    plain = OmegaConf.to_container(cfg, resolve=True)
    env = make_train_env(cfg)
    a = make_agent(cfg, env)
    env.close()
    save_agent_checkpoint(tmp_path / "ckpt.pt", a, plain)
    b, _, _ = load_agent(tmp_path / "ckpt.pt")
    assert sorted(b.optimizers) == sorted(a.optimizers) and list(b.update_views) == ["smg"]
    x = torch.randint(0, 256, (2, 9, 84, 84), dtype=torch.uint8)
    sa, sb = a.auxiliaries["smg"].loss.model, b.auxiliaries["smg"].loss.model
    with torch.no_grad():
        torch.testing.assert_close(sb.background(x), sa.background(x))
        assert sb.learn_mask == (preset == "smg")
