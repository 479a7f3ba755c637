"""SODA and SGQN composed onto the pixel SAC agent: what runs on which rows, gradient routes in the agent's update,
the GMM swap, and checkpoints that rebuild into the agent that wrote them."""

from pathlib import Path

import pytest
import torch
from tensordict import TensorDict
from torch import nn
from torchrl.data import Bounded

from torchrl_pqda.agents import PixelSAC, SACConfig, add_sgqn, add_soda
from torchrl_pqda.agents.sgqn import critic_q
from torchrl_pqda.objectives.attribution import AttributionMask
from torchrl_pqda.runner.checkpoint import load_agent, save_agent_checkpoint
from torchrl_pqda.runner.config import compose
from torchrl_pqda.runner.factories import make_agent

SPEC = Bounded(-1, 1, shape=(2,))
ROOT = Path(__file__).resolve().parents[2]
SGQN_VIEWS = {"pixels": "feature", "pixels_masked": "feature_aug"}


def batch(n=8, seed=0, mask=False):
    g = torch.Generator().manual_seed(seed)
    pix = lambda: torch.randint(0, 256, (n, 9, 84, 84), dtype=torch.uint8, generator=g)
    td = TensorDict(pixels=pix(), pixels_aug=pix(), pixels_overlay=pix(), action=torch.rand(n, 2, generator=g) * 2 - 1,
                    next=TensorDict(pixels=pix(), reward=torch.rand(n, 1, generator=g),
                                    done=torch.zeros(n, 1, dtype=torch.bool),
                                    terminated=torch.zeros(n, 1, dtype=torch.bool), batch_size=[n]),
                    batch_size=[n])
    if mask:
        td["mask"] = (torch.rand(n, 3, 84, 84, generator=g) < 0.2).to(torch.uint8)
    return td


def agent(**kw):
    torch.manual_seed(0)
    return PixelSAC(SPEC, 9, 84, SACConfig(hidden_dim=32, encoder_layers=2, **kw))


def hit(params):
    return any(p.grad is not None and p.grad.abs().sum() > 0 for p in params)


def routes(a, out, key, heads):
    for p in a.parameters():
        p.grad = None
    out[key].backward(retain_graph=True)
    return {
        "convs": hit(a.encoder.module.convs.parameters()),
        "encoder_head": hit(a.encoder.module.head.parameters()),
        "q": hit(a.loss.qvalue_network_params.values(True, True)),
        "actor": hit(a.loss.actor_network_params.values(True, True)),
        "method_heads": hit(heads),
    }


def stepped(a, name):
    return {id(p) for g in a.optimizers[name].param_groups for p in g["params"]}


def test_soda_runs_on_every_row_and_sac_on_the_first_rows_every_other_update():
    a = agent(batch_size=4, views={"pixels": "feature"})  # SODA's preset encodes the clean view only
    add_soda(a, projection_dim=8)
    rows = {"encoder": [], "trunk": []}
    a.encoder.module.head.register_forward_hook(lambda m, i, o: rows["encoder"].append(i[0].shape[0]))
    a.encoder.module.convs.register_forward_hook(lambda m, i, o: rows["trunk"].append(i[0].shape[0]))
    metrics = a.update(batch(n=8))
    assert "loss_soda" not in metrics and rows["encoder"] == [4]  # update 1: SAC on 4 rows, SODA does not run
    rows = {"encoder": [], "trunk": []}
    metrics = a.update(batch(n=8, seed=1))
    assert "loss_soda" in metrics
    assert rows["encoder"] == [4] and sorted(rows["trunk"]) == [4, 8, 8]  # SAC 4 rows; SODA online + target 8
    with pytest.raises(ValueError, match="batch_size"):
        agent(batch_size=0)


def test_soda_route_in_the_agent_trunk_and_its_heads_only():
    a = agent(views={"pixels": "feature"})
    soda = add_soda(a, projection_dim=8, every=1)
    projection = [p for p in soda.encoder_network_params["1"].values(True, True) if isinstance(p, nn.Parameter)]
    heads = [*projection, *soda.predictor.parameters()]  # (the projection's BatchNorm statistics are buffers)
    # stepped apart, as the reference's soda_optimizer: its heads and the shared trunk, not the encoder's head
    assert "loss_soda" not in set(a.losses(batch()).keys()) and a.auxiliaries["soda"].separate
    assert {id(p) for p in [*heads, *a.encoder.module.convs.parameters()]} == stepped(a, "soda_optim")
    r = routes(a, a.auxiliaries["soda"](batch()), "loss_soda", heads)
    assert r == {"convs": True, "encoder_head": False, "q": False, "actor": False, "method_heads": True}
    coupled = agent(views={"pixels": "feature"})  # separate=False: a term of the critic's objective
    soda = add_soda(coupled, projection_dim=8, every=1, separate=False)
    assert "loss_soda" in set(coupled.losses(batch()).keys())
    assert stepped(coupled, "soda_optim").isdisjoint(id(p) for p in coupled.encoder.parameters())


def test_soda_target_follows_the_online_branch_after_sodas_own_step():
    a = agent(views={"pixels": "feature"})
    soda = add_soda(a, projection_dim=8, every=1, tau=0.1)
    target0 = soda.target_encoder_network_params.clone()
    a.update(batch())  # SAC's step, then SODA's, then the momentum update (the reference's update_soda order)
    moved = 0
    for k, online in soda.encoder_network_params.items(True, True):
        if isinstance(online, nn.Parameter):
            torch.testing.assert_close(soda.target_encoder_network_params[k], 0.9 * target0[k] + 0.1 * online.data)
            moved += not torch.equal(online.data, target0[k])
    assert moved  # the online branch was stepped, so the target is not its copy


def test_sgqn_masks_with_the_current_critic_and_routes_each_term():
    a = agent(consistency="q_orig", detach_clean_q=False, views=SGQN_VIEWS)
    add_sgqn(a, quantile=0.9, every=1, seed=0)
    td = batch()
    expected = AttributionMask(critic_q(a), 0.9, modules=[a.encoder.module, a.loss.qvalue_network])(td.clone())
    out = a.losses(td)
    assert all(p.grad is None for p in a.parameters())  # the attribution touched no parameter's .grad
    assert torch.equal(td["attribution_mask"], expected["attribution_mask"])
    keep = td["attribution_mask"].bool().repeat_interleave(3, dim=1)
    assert torch.equal(td["pixels_masked"][keep], td["pixels"][keep])
    assert (td["pixels_masked"][~keep] == td["pixels_masked"][~keep][0]).all()
    assert "loss_q_orig" in set(out.keys()) and "loss_attribution" not in set(out.keys())  # the prediction is stepped apart
    decoder = list(a.auxiliaries["sgqn"].loss.prediction.decoder.parameters())
    assert {id(p) for p in [*decoder, *a.encoder.parameters()]} == stepped(a, "sgqn_optim")  # aux_optimizer's
    r = routes(a, out, "loss_q_orig", decoder)
    assert r == {"convs": True, "encoder_head": True, "q": True, "actor": False, "method_heads": False}
    before = td["attribution_mask"].clone()
    r = routes(a, a.auxiliaries["sgqn"](td), "loss_attribution", decoder)
    assert r == {"convs": True, "encoder_head": True, "q": False, "actor": False, "method_heads": True}
    assert torch.equal(td["attribution_mask"], before)  # its target is recomputed beside, not over, the view's mask


def test_sgqn_attributes_before_the_critic_step_and_again_after_it():
    a = agent(consistency="q_orig", detach_clean_q=False, views=SGQN_VIEWS)
    add_sgqn(a, every=2, seed=0)
    calls = []
    a.update_views["attribution"].register_forward_hook(lambda m, i, o: calls.append(int(a.num_updates)))
    metrics = [a.update(batch(seed=s)) for s in (0, 1)]
    assert calls == [1, 2, 2]  # the view every update; the prediction's target after the step, every 2nd
    assert "loss_attribution" not in metrics[0] and "loss_attribution" in metrics[1]


def test_sgqn_gmm_reads_the_buffer_mask_and_computes_no_attribution():
    a = agent(consistency="q_orig", detach_clean_q=False, views=SGQN_VIEWS)
    add_sgqn(a, mask="buffer", every=1, seed=0)
    assert list(a.update_views) == ["sgqn_masked"]
    td = batch(mask=True)
    a.losses(td)
    keep = td["mask"].bool().repeat_interleave(3, dim=1)
    assert "attribution_mask" not in td and torch.equal(td["pixels_masked"][keep], td["pixels"][keep])
    with pytest.raises(KeyError, match="mask"):
        a.losses(batch())  # no stored mask: a clear error, not an attribution fallback


def test_sgqn_needs_its_view_encoded_and_views_are_checked():
    with pytest.raises(ValueError, match="pixels_masked"):
        add_sgqn(agent(consistency="q_orig", views={"pixels": "feature", "pixels_aug": "feature_aug"}))
    with pytest.raises(ValueError, match="mask"):
        add_sgqn(agent(), mask="gt")
    a = agent()
    with pytest.raises(TypeError, match="nn.Module"):
        a.add_view("f", lambda td: td)
    a.add_view("noop", nn.Identity())
    with pytest.raises(ValueError, match="already"):
        a.add_view("noop", nn.Identity())


@pytest.mark.parametrize("preset", ["soda", "sgqn"])
def test_a_method_checkpoint_rebuilds_into_the_same_agent(preset, tmp_path):
    from omegaconf import OmegaConf

    from torchrl_pqda.envs import make_env

    cfg = compose("budget=smoke", f"algo={preset}", "agent.hidden_dim=32")
    env = make_env("cartpole-swingup", seed=0, render_quality="fast")
    a = make_agent(cfg, env)
    assert preset in a.auxiliaries
    save_agent_checkpoint(tmp_path / "ckpt.pt", a, OmegaConf.to_container(cfg, resolve=True))
    restored, _, _ = load_agent(tmp_path / "ckpt.pt")
    assert set(restored.optimizers) == set(a.optimizers) and list(restored.update_views) == list(a.update_views)
    for (k, v), (k2, v2) in zip(a.state_dict().items(), restored.state_dict().items()):
        assert k == k2
        assert torch.equal(v["generator"], v2["generator"]) if k.endswith("_extra_state") else torch.equal(v, v2)


def test_the_masked_views_draws_resume_with_the_agent_state():
    a = agent(consistency="q_orig", detach_clean_q=False, views=SGQN_VIEWS)
    add_sgqn(a, mask="buffer", seed=0)
    view = a.update_views["sgqn_masked"]
    view(batch(mask=True))
    state = a.state_dict()
    first = view(batch(mask=True))["pixels_masked"]
    b = agent(consistency="q_orig", detach_clean_q=False, views=SGQN_VIEWS)
    add_sgqn(b, mask="buffer", seed=0)
    fresh = b.update_views["sgqn_masked"](batch(mask=True))["pixels_masked"]
    assert not torch.equal(fresh, first)  # a fresh generator draws another fill value ...
    b.load_state_dict(state)
    assert torch.equal(b.update_views["sgqn_masked"](batch(mask=True))["pixels_masked"], first)  # ... a loaded one not
