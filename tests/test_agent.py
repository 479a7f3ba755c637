"""Pixel SAC agent: gradient routes (critic trains the encoder, actor does not), one real update."""

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded

from torchrl_pqda.modules import (
    PixelEncoder,
    PixelSAC,
    SACConfig,
    load_agent,
    load_policy,
    save_agent_checkpoint,
)

SPEC = Bounded(-1, 1, shape=(2,))


def fake_batch(n=8, aug=False, seed=0):
    g = torch.Generator().manual_seed(seed)
    pix = lambda: torch.randint(0, 256, (n, 9, 84, 84), dtype=torch.uint8, generator=g)
    td = TensorDict(
        pixels=pix(),
        action=torch.rand(n, 2, generator=g) * 2 - 1,
        next=TensorDict(pixels=pix(), reward=torch.rand(n, 1, generator=g),
                        done=torch.zeros(n, 1, dtype=torch.bool), terminated=torch.zeros(n, 1, dtype=torch.bool),
                        batch_size=[n]),
        batch_size=[n],
    )
    if aug:
        td["pixels_aug"] = pix()
    return td


def small_agent(**kw):
    return PixelSAC(SPEC, 9, 84, SACConfig(hidden_dim=32, **kw))


def grads_of(loss, agent, key):
    for p in agent.parameters():
        p.grad = None
    agent.loss.log_alpha.grad = None
    out = agent.loss(agent.encode(fake_batch()))
    out[key].backward()
    enc = any(p.grad is not None and p.grad.abs().sum() > 0 for p in agent.encoder.parameters())
    actor = any(p.grad is not None and p.grad.abs().sum() > 0 for p in agent.loss.actor_network_params.values(True, True))
    q = any(p.grad is not None and p.grad.abs().sum() > 0 for p in agent.loss.qvalue_network_params.values(True, True))
    tgt = any(p.grad is not None for p in agent.target_encoder.parameters())
    return enc, actor, q, tgt


def test_encoder_shapes_and_layers():
    assert PixelEncoder(9, 84, num_layers=11)(torch.zeros(1, 9, 84, 84, dtype=torch.uint8)).shape == (1, 50)
    with pytest.raises(ValueError, match="channels"):
        PixelEncoder(9, 84)(torch.zeros(1, 3, 84, 84, dtype=torch.uint8))
    with pytest.raises(ValueError, match="do not fit"):
        PixelEncoder(9, 20, num_layers=11)


def test_critic_loss_trains_encoder_and_q_only():
    agent = small_agent()
    enc, actor, q, tgt = grads_of(None, agent, "loss_qvalue")
    assert enc and q and not actor and not tgt


def test_actor_loss_leaves_encoder_and_q_untouched():
    agent = small_agent()
    enc, actor, q, tgt = grads_of(None, agent, "loss_actor")
    assert actor and not enc and not q and not tgt


def test_update_changes_encoder_through_critic_and_steps_targets():
    torch.manual_seed(0)
    agent = small_agent()
    enc0 = [p.clone() for p in agent.encoder.parameters()]
    tgt0 = [p.clone() for p in agent.target_encoder.parameters()]
    actor0 = [p.clone() for p in agent.loss.actor_network_params.values(True, True)]
    agent.update(fake_batch())  # update 1: critic only (actor every 2 updates)
    assert any(not torch.equal(a, b) for a, b in zip(enc0, agent.encoder.parameters()))
    assert all(torch.equal(a, b) for a, b in zip(actor0, agent.loss.actor_network_params.values(True, True)))
    assert all(torch.equal(a, b) for a, b in zip(tgt0, agent.target_encoder.parameters()))
    metrics = agent.update(fake_batch(seed=1))  # update 2: actor, alpha and targets too
    assert any(not torch.equal(a, b) for a, b in zip(actor0, agent.loss.actor_network_params.values(True, True)))
    assert any(not torch.equal(a, b) for a, b in zip(tgt0, agent.target_encoder.parameters()))
    assert {"loss_actor", "loss_qvalue", "loss_alpha", "alpha", "q_mean"} <= set(metrics)


def test_encoder_runs_once_per_batch_and_view():
    agent = small_agent(consistency="paqc")
    calls = []
    agent.encoder.module.register_forward_hook(lambda m, i, o: calls.append(i[0].shape[0]))
    agent.target_encoder.module.register_forward_hook(lambda m, i, o: calls.append(-i[0].shape[0]))
    agent.update(fake_batch(n=8, aug=True))
    assert calls == [8, 8, -8]  # online: once per view (clean, augmented); target: next frames once


def test_one_update_on_a_real_env_batch():
    from torchrl_pqda.envs import make_env

    env = make_env("cartpole-swingup", seed=0, render_quality="fast")
    td = env.rollout(8)
    agent = PixelSAC(env.action_spec, 9, 84, SACConfig(hidden_dim=64))
    metrics = agent.update(td)
    assert all(torch.isfinite(torch.tensor(v)) for v in metrics.values())
    with torch.no_grad():
        action = agent.policy(env.reset())["action"]
    assert env.action_spec.is_in(action)


def test_checkpoint_round_trip(tmp_path):
    agent = small_agent()
    agent.update(fake_batch())
    cfg = {"env": {"image_size": 84, "task": "cartpole-swingup"}}
    save_agent_checkpoint(tmp_path / "ckpt.pt", agent, cfg)
    restored, cfg2, _ = load_agent(tmp_path / "ckpt.pt")
    assert cfg2 == cfg
    for a, b in zip(agent.state_dict().values(), restored.state_dict().values()):
        assert torch.equal(a, b)
    policy, _ = load_policy(tmp_path / "ckpt.pt")
    td = TensorDict(pixels=torch.zeros(1, 9, 84, 84, dtype=torch.uint8), batch_size=[1])
    with torch.no_grad():
        assert torch.equal(policy(td.clone())["action"], agent.policy(td.clone())["action"])
    with pytest.raises(FileNotFoundError, match="nope"):
        load_agent(tmp_path / "nope.pt")
