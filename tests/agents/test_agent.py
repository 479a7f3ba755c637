"""Pixel SAC agent: gradient routes (critic trains the encoder, actor does not), one real update."""

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded

from torchrl_pqda.agents import AuxiliaryLoss, PixelSAC, SACConfig
from torchrl_pqda.modules import PixelEncoder
from torchrl_pqda.runner.checkpoint import load_agent, load_policy, save_agent_checkpoint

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
    agent.encoder.module.convs.register_forward_hook(lambda m, i, o: calls.append(i[0].shape[0]))  # conv passes
    agent.target_encoder.module.convs.register_forward_hook(lambda m, i, o: calls.append(-i[0].shape[0]))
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


class FeatureDecoder(AuxiliaryLoss):
    """A toy auxiliary term: predict the clean features from the augmented ones."""

    def __init__(self, every=1, encoder=None):
        super().__init__(lr=1e-2, every=every)
        self.head = torch.nn.Linear(50, 50)
        self.encoder = encoder  # a module shared with the agent: its parameters get no second optimiser
        self.steps = 0

    def forward(self, batch):
        loss = (self.head(batch["feature_aug"]) - batch["feature"].detach()).pow(2).mean()
        return TensorDict(loss_decode=loss, decode_scale=self.head.weight.detach().abs().mean())

    def after_step(self):
        self.steps += 1


def test_auxiliary_terms_compose_into_the_update():
    agent = small_agent(views={"pixels": "feature", "pixels_aug": "feature_aug"})
    decoder = FeatureDecoder(every=2)
    agent.add_auxiliary("decoder", decoder)
    assert agent.optimizers["decoder_optim"].param_groups[0]["params"] == list(decoder.head.parameters())
    head0 = decoder.head.weight.clone()
    metrics = agent.update(fake_batch(aug=True))  # update 1: the term does not run
    assert "loss_decode" not in metrics and decoder.steps == 0 and torch.equal(head0, decoder.head.weight)
    metrics = agent.update(fake_batch(aug=True, seed=1))  # update 2: it runs, is logged, steps, is told
    assert {"loss_decode", "decode_scale"} <= set(metrics) and decoder.steps == 1
    assert not torch.equal(head0, decoder.head.weight)
    # its loss reaches the encoder (through the augmented features) and its own head, not the actor
    for p in agent.parameters():
        p.grad = None
    agent.losses(fake_batch(aug=True), update=2)["loss_decode"].backward()
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in agent.encoder.parameters())
    assert all(p.grad is None for p in agent.loss.actor_network_params.values(True, True))


def test_auxiliary_sharing_agent_modules_and_bad_names():
    agent = small_agent()
    agent.add_auxiliary("decoder", FeatureDecoder(encoder=agent.encoder))
    own = agent.optimizers["decoder_optim"].param_groups[0]["params"]
    assert {id(p) for p in own}.isdisjoint(id(p) for p in agent.encoder.parameters())
    with pytest.raises(ValueError, match="decoder"):
        agent.add_auxiliary("decoder", FeatureDecoder())
    with pytest.raises(TypeError, match="AuxiliaryLoss"):
        agent.add_auxiliary("other", torch.nn.Linear(1, 1))
    with pytest.raises(ValueError, match="every"):
        FeatureDecoder(every=0)


def test_auxiliary_state_round_trips_through_a_run_checkpoint(tmp_path):
    from torchrl_pqda.runner.checkpoint import load_run, save_run
    from torchrl_pqda.runner.counters import RunCounters

    views = {"pixels": "feature", "pixels_aug": "feature_aug"}
    agent = PixelSAC(SPEC, 9, 84, SACConfig(hidden_dim=32, views=views), auxiliaries={"decoder": FeatureDecoder()})
    agent.update(fake_batch(aug=True))
    save_run(tmp_path, agent, {"env": {"image_size": 84}}, RunCounters(frames=1))
    fresh = PixelSAC(SPEC, 9, 84, SACConfig(hidden_dim=32, views=views), auxiliaries={"decoder": FeatureDecoder()})
    load_run(tmp_path, fresh)
    assert torch.equal(fresh.auxiliaries["decoder"].head.weight, agent.auxiliaries["decoder"].head.weight)
    saved = agent.optimizers["decoder_optim"].state_dict()["state"][0]["exp_avg"]
    assert torch.equal(fresh.optimizers["decoder_optim"].state_dict()["state"][0]["exp_avg"], saved)
    with pytest.raises(KeyError, match="extra_optim"):  # an agent with a term the checkpoint did not have
        load_run(tmp_path, PixelSAC(SPEC, 9, 84, SACConfig(hidden_dim=32, views=views),
                                    auxiliaries={"decoder": FeatureDecoder(), "extra": FeatureDecoder()}))


def test_a_torchrl_loss_module_composes_as_it_is():
    """SODA's loss (a LossModule over the agent's own conv trunk) joins the update with its momentum target."""
    from torchrl_pqda.objectives.soda import SODALoss

    class Trunk(torch.nn.Module):  # the encoder's conv trunk on uint8 frames (scaled as PixelEncoder scales them)
        def __init__(self, convs):
            super().__init__()
            self.convs = convs

        def forward(self, pixels):
            return self.convs(pixels.float() / 255.0 - 0.5)

    agent = small_agent(encoder_layers=1, views={"pixels": "feature", "pixels_aug": "feature_aug"})
    trunk = Trunk(agent.encoder.module.convs)  # shared, not copied: the critic optimiser already steps it
    soda = SODALoss(trunk, trunk_dim=32 * 41 * 41, projection_dim=8)
    agent.add_auxiliary("soda", AuxiliaryLoss(soda, lr=1e-3, every=2, tau=0.5))
    own = agent.optimizers["soda_optim"].param_groups[0]["params"]
    assert {id(p) for p in own}.isdisjoint(id(p) for p in trunk.parameters()) and own
    target0 = soda.target_encoder_network_params.clone()
    agent.update(fake_batch(aug=True))
    assert (soda.target_encoder_network_params == target0).all()  # update 1: SODA does not run
    metrics = agent.update(fake_batch(aug=True, seed=1))
    assert "loss_soda" in metrics
    assert not (soda.target_encoder_network_params == target0).all()  # stepped, then soft-updated
    with pytest.raises(ValueError, match="tau"):
        AuxiliaryLoss(torch.nn.Linear(1, 1), tau=0.1)


@torch.no_grad()
def test_paqc_action_reads_the_augmented_views_own_projection():
    """With ``actor_projection="own"``, ``a' = mu(Aug(s))`` is the actor on its own projection of the augmented
    frames' conv trunk, not on the critic's augmented features. Fails when the augmented actor input is not
    wired (made as a bug in a copy: ``actor_observation_aug=None`` in ``PixelSAC``, so ``a'`` read the critic's
    features; this test failed)."""
    from tensordict.nn import set_interaction_type
    from torchrl.envs.utils import ExplorationType

    agent = small_agent(consistency="paqc", actor_projection="own",
                        views={"pixels": "feature", "pixels_aug": "feature_aug"})
    batch = agent.encode(fake_batch(aug=True))
    calls = []
    mean = agent.loss.policy_mean
    agent.loss.policy_mean = lambda td, key: calls.append((key, td.get(key))) or mean(td, key)
    agent.loss(batch)
    aug_key, aug_input = next((k, v) for k, v in calls if "feature_aug" in str(k))
    trunk = agent.encoder.module.conv_features(batch["pixels_aug"])
    torch.testing.assert_close(aug_input.float(), trunk.float())  # the trunk of the augmented frames
    with set_interaction_type(ExplorationType.DETERMINISTIC):
        expected = agent.policy(TensorDict(pixels=batch["pixels_aug"], batch_size=batch.shape))["action"]
    torch.testing.assert_close(mean(batch, aug_key), expected)  # what the collection policy would act
