"""The agent's SAC details: DMControl-GB's by default (or by config where they cost), the others reachable."""

import torch
from tensordict import TensorDict
from torch import nn
from torchrl.data import Bounded

from torchrl_pqda.agents import PixelSAC, SACConfig
from torchrl_pqda.agents.pixel_sac import LEGACY_CONFIG, actor_input
from torchrl_pqda.runner.checkpoint import load_agent, save_agent_checkpoint

SPEC = Bounded(-1, 1, shape=(2,))


def small(**kwargs) -> SACConfig:
    return SACConfig(hidden_dim=16, encoder_layers=2, **kwargs)


def orthogonal(w: torch.Tensor, gain2: float = 1.0) -> bool:
    """``w``'s rows (or columns, whichever are fewer) are orthogonal with squared norm ``gain2``."""
    small_side = w @ w.T if w.shape[0] <= w.shape[1] else w.T @ w
    return torch.allclose(small_side, gain2 * torch.eye(small_side.shape[0]), atol=1e-4)


def test_defaults_are_dmcgb_init_log_std_squash_input_scaling_and_trunk_end():
    agent = PixelSAC(SPEC, 9, 84, small())
    enc = agent.encoder.module
    convs = [m for m in enc.convs if isinstance(m, nn.Conv2d)]
    for conv in convs:  # delta-orthogonal: only the kernel centre is non-zero, orthogonal with ReLU gain
        centre, off_centre = conv.weight[:, :, 1, 1], conv.weight.detach().clone()
        off_centre[:, :, 1, 1] = 0  # (two float sums in different orders need not be equal: compare zeros)
        assert torch.count_nonzero(off_centre) == 0 and torch.count_nonzero(conv.bias) == 0
        assert orthogonal(centre, gain2=2.0)
    assert isinstance(enc.convs[-2], nn.Conv2d)  # no ReLU after the last conv, then Flatten
    assert enc.pixel_offset == 0.0  # pixels / 255
    linears = [m for net in (agent.actor, enc.head) for m in net.modules() if isinstance(m, nn.Linear)]
    assert all(orthogonal(m.weight) and m.bias.abs().sum() == 0 for m in linears)
    q_weights = [v for v in agent.loss.qvalue_network_params.values(True, True) if v.ndim == 3]  # [copy, out, in]
    assert all(orthogonal(w[i]) for w in q_weights for i in range(2))  # each Q copy, after SACLoss re-drew it
    # log-std squashed into [-10, 2]: even huge features give scales within [e^-10, e^2]
    td = TensorDict({actor_input("feature"): torch.randn(64, 50) * 1e4}, batch_size=[64])
    scale = agent.actor.module[0](td)["scale"]  # the TensorDictModule writing loc and scale
    assert scale.log().min() >= -10 - 1e-4 and scale.log().max() <= 2 + 1e-4


def test_legacy_details_stay_reachable_and_old_checkpoints_keep_them(tmp_path):
    legacy = PixelSAC(SPEC, 9, 84, small(**LEGACY_CONFIG))
    enc = legacy.encoder.module
    assert isinstance(enc.convs[-2], nn.ReLU) and enc.pixel_offset == -0.5
    assert enc.convs[0].weight[:, :, 0, 0].abs().sum() > 0  # PyTorch's init
    save_agent_checkpoint(tmp_path / "old.pt", legacy, {"env": {"image_size": 84}})
    ckpt = torch.load(tmp_path / "old.pt", weights_only=False)
    for field in LEGACY_CONFIG:  # a checkpoint written before these fields existed
        del ckpt["sac_config"][field]
    torch.save(ckpt, tmp_path / "old.pt")
    restored, _, _ = load_agent(tmp_path / "old.pt")
    assert {k: getattr(restored.config, k) for k in LEGACY_CONFIG} == LEGACY_CONFIG
    pixels = TensorDict(pixels=torch.randint(0, 256, (3, 9, 84, 84), dtype=torch.uint8), batch_size=[3])
    assert torch.equal(restored.encoder(pixels.clone())["feature"], legacy.encoder(pixels.clone())["feature"])


def fake_batch(n=8, seed=0):
    g = torch.Generator().manual_seed(seed)
    pix = lambda: torch.randint(0, 256, (n, 9, 84, 84), dtype=torch.uint8, generator=g)
    return TensorDict(
        pixels=pix(), action=torch.rand(n, 2, generator=g) * 2 - 1,
        next=TensorDict(pixels=pix(), reward=torch.rand(n, 1, generator=g), done=torch.zeros(n, 1, dtype=torch.bool),
                        terminated=torch.zeros(n, 1, dtype=torch.bool), batch_size=[n]),
        batch_size=[n],
    )


def test_critic_first_steps_the_actor_on_the_stepped_critic_and_leaves_the_critic_as_it_was():
    agents = {}
    for first in (True, False):
        torch.manual_seed(0)
        agents[first] = PixelSAC(SPEC, 9, 84, small(critic_first=first))
        for seed in (0, 1):  # the second update steps the actor (actor_update_freq=2)
            torch.manual_seed(10 + seed)
            metrics = agents[first].update(fake_batch(seed=seed))
        agents[first].metrics = metrics
    new, old = agents[True], agents[False]
    q_new, q_old = new.loss.qvalue_network_params, old.loss.qvalue_network_params
    assert all(torch.equal(q_new.get(k), q_old.get(k)) for k in q_new.keys(True, True))  # same critic step
    assert all(torch.equal(a, b) for a, b in zip(new.encoder.parameters(), old.encoder.parameters()))
    # the actor's loss read the stepped Q heads: another loss, another actor step
    assert new.metrics["loss_actor"] != old.metrics["loss_actor"]
    assert not all(torch.equal(a, b) for a, b in zip(new.actor.parameters(), old.actor.parameters()))


def test_actor_with_its_own_projection_reads_the_detached_trunk_and_the_next_action_the_online_encoder():
    agent = PixelSAC(SPEC, 9, 84, small(actor_projection="own", next_action="online", consistency="paqc"))
    enc = agent.encoder.module
    projection = next(m for m in agent.actor.modules() if isinstance(m, nn.Linear))
    assert projection.in_features == enc.trunk_dim and projection.out_features == 50  # its own, over the trunk
    calls = []
    enc.convs.register_forward_hook(lambda m, i, o: calls.append(i[0].shape[0]))
    agent.target_encoder.module.convs.register_forward_hook(lambda m, i, o: calls.append(-i[0].shape[0]))
    heads = []
    enc.head.register_forward_hook(lambda m, i, o: heads.append(1))
    batch = fake_batch()
    batch["pixels_aug"] = batch["pixels"].flip(-1)
    out = agent.losses(batch)
    assert calls == [8, 8, -8, 8]  # clean, augmented, target on next frames, online on next frames (the action)
    assert torch.equal(batch["next", "actor_input", "feature"], enc.conv_features(batch["next", "pixels"]))
    out["loss_actor"].backward(retain_graph=True)  # the actor's loss trains its projection, never the encoder
    assert projection.weight.grad is not None and all(p.grad is None for p in enc.parameters())
    out["loss_qvalue"].backward()
    assert all(p.grad is not None for p in enc.parameters())
    heads.clear()
    agent.policy(TensorDict(pixels=batch["pixels"], batch_size=[8]))
    assert heads == []  # the collection policy runs the trunk and the actor, not the critic's projection
    batch = fake_batch(seed=1)
    batch["pixels_aug"] = batch["pixels"].flip(-1)
    metrics = agent.update(batch)
    assert all(torch.isfinite(torch.tensor(v)) for v in metrics.values())
