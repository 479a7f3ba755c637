"""PAQCLoss (eq. 4-5): values against an independent computation, gradient routes, options, keys, state."""

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_pqda.modules.heads import make_actor, make_qvalue
from torchrl_pqda.objectives import PAQCLoss

SPEC = Bounded(-1, 1, shape=(2,))
N = 6


def batch(seed=0, obs="feature", obs_aug="feature_aug"):
    g = torch.Generator().manual_seed(seed)
    nxt = TensorDict({obs: torch.randn(N, 8, generator=g), "reward": torch.randn(N, 1, generator=g),
                      "done": torch.zeros(N, 1, dtype=torch.bool),
                      "terminated": torch.zeros(N, 1, dtype=torch.bool)}, batch_size=[N])
    return TensorDict({obs: torch.randn(N, 8, generator=g), obs_aug: torch.randn(N, 8, generator=g),
                       "action": torch.rand(N, 2, generator=g) * 2 - 1, "next": nxt}, batch_size=[N])


def make_loss(key="feature", **kw):
    torch.manual_seed(0)
    loss = PAQCLoss(make_actor(SPEC, 8, 16, key), make_qvalue(SPEC, 8, 16, key), loss_function="l2", **kw)
    loss.make_value_estimator(gamma=0.99)
    return loss


def q_heads(loss, feature, action):
    """Q_i(feature, action) for each head, by loading head i's parameters into the module: no vmap."""
    out = []
    for i in range(loss.num_qvalue_nets):
        with loss.qvalue_network_params[i].to_module(loss.qvalue_network):
            out.append(loss.qvalue_network.module(feature, action).squeeze(-1))
    return torch.stack(out)


def mu(loss, feature):
    td = TensorDict(feature=feature, batch_size=feature.shape[:1])
    with set_exploration_type(ExplorationType.DETERMINISTIC), loss.actor_network_params.to_module(loss.actor_network):
        return loss.actor_network(td)["action"]


@torch.no_grad()
def test_loss_paqc_matches_eq5_computed_independently():
    loss = make_loss(lmbda=0.7)
    td = batch()
    out = loss(td.clone())
    a_prime = mu(loss, td["feature_aug"])
    expected = (q_heads(loss, td["feature"], td["action"]) - q_heads(loss, td["feature_aug"], a_prime)).pow(2)
    torch.testing.assert_close(out["loss_paqc"], 0.7 * expected.mean(0).mean())
    gap = (q_heads(loss, td["feature"], td["action"]) - q_heads(loss, td["feature_aug"], a_prime)).abs().mean()
    torch.testing.assert_close(out["q_gap"], gap)


@torch.no_grad()
def test_q_orig_differs_from_paqc_exactly_by_the_action():
    td = batch()
    q_orig = make_loss(consistency="q_orig")
    out = q_orig(td.clone())
    assert "loss_paqc" not in out  # the term logs under its own name
    expected = (q_heads(q_orig, td["feature"], td["action"]) - q_heads(q_orig, td["feature_aug"], td["action"]))
    torch.testing.assert_close(out["loss_q_orig"], expected.pow(2).mean())
    paqc = make_loss(consistency="paqc")  # same seed, same weights
    assert not torch.allclose(paqc(td.clone())["loss_paqc"], out["loss_q_orig"])
    # with a policy whose mean is the buffer action, the two coincide
    td2 = td.clone()
    td2["action"] = mu(paqc, td["feature_aug"])
    torch.testing.assert_close(paqc(td2.clone())["loss_paqc"], q_orig(td2.clone())["loss_q_orig"])


@torch.no_grad()
def test_reduce_heads_min_and_sac_terms_unchanged():
    td = batch()
    plain = make_loss(consistency="none")(td.clone())
    paqc = make_loss(consistency="paqc", reduce_heads="min")
    out = paqc(td.clone())
    a_prime = mu(paqc, td["feature_aug"])
    q, q_aug = q_heads(paqc, td["feature"], td["action"]), q_heads(paqc, td["feature_aug"], a_prime)
    torch.testing.assert_close(out["loss_paqc"], (q.min(0)[0] - q_aug.min(0)[0]).pow(2).mean())
    # the SAC critic loss is the same with or without the consistency term
    torch.testing.assert_close(out["loss_qvalue"], plain["loss_qvalue"])
    assert "loss_paqc" not in plain


@torch.no_grad()
def test_reduce_heads_sum_weighs_each_head_as_the_critic_loss_does():
    td = batch()
    loss = make_loss(lmbda=0.7, reduce_heads="sum")
    out = loss(td.clone())
    a_prime = mu(loss, td["feature_aug"])
    gap = (q_heads(loss, td["feature"], td["action"]) - q_heads(loss, td["feature_aug"], a_prime)).pow(2)
    torch.testing.assert_close(out["loss_paqc"], 0.7 * gap.sum(0).mean())  # summed over heads, as L_Q
    mean = make_loss(lmbda=0.7, reduce_heads="mean")(td.clone())["loss_paqc"]
    torch.testing.assert_close(out["loss_paqc"], loss.num_qvalue_nets * mean)


@torch.no_grad()
def test_clean_action_policy_compares_q_at_the_policy_mean_on_both_sides():
    """Theorem 1's form: ``(Q(s, mu(s)) - Q(Aug(s), mu(Aug(s))))^2``; an identical view gives exactly 0, where
    eq. 5's buffer action leaves the action gap."""
    td = batch()
    loss = make_loss(lmbda=0.7, clean_action="policy")
    out = loss(td.clone())
    q_pol = q_heads(loss, td["feature"], mu(loss, td["feature"]))
    q_aug = q_heads(loss, td["feature_aug"], mu(loss, td["feature_aug"]))
    torch.testing.assert_close(out["loss_paqc"], 0.7 * (q_pol - q_aug).pow(2).mean(0).mean())
    same = td.clone()
    same["feature_aug"] = td["feature"]
    assert float(loss(same.clone())["loss_paqc"]) == 0.0
    assert float(make_loss(clean_action="buffer")(same.clone())["loss_paqc"]) > 0  # the action gap remains


@torch.no_grad()
def test_view_and_action_gaps_are_logged_apart():
    td = batch()
    loss = make_loss()
    out = loss(td.clone())
    q = q_heads(loss, td["feature"], td["action"])
    q_pol = q_heads(loss, td["feature"], mu(loss, td["feature"]))
    q_aug = q_heads(loss, td["feature_aug"], mu(loss, td["feature_aug"]))
    torch.testing.assert_close(out["q_gap_view"], (q_pol - q_aug).abs().mean())
    torch.testing.assert_close(out["q_gap_action"], (q - q_pol).abs().mean())
    assert "q_gap_view" not in make_loss(consistency="svea")(td.clone())


def _grads(loss, key, td):
    for p in loss.parameters():
        p.grad = None
    td = td.clone()
    for k in ("feature", "feature_aug"):
        td[k] = td[k].requires_grad_(True)
    loss(td)[key].backward()
    nonzero = lambda ps: any(p.grad is not None and p.grad.abs().sum() > 0 for p in ps)
    return {
        "actor": nonzero(loss.actor_network_params.values(True, True)),
        "critic": nonzero(loss.qvalue_network_params.values(True, True)),
        "target": any(p.grad is not None for p in loss.target_qvalue_network_params.values(True, True)),
        "clean_feature": td["feature"].grad is not None and td["feature"].grad.abs().sum() > 0,
        "aug_feature": td["feature_aug"].grad is not None and td["feature_aug"].grad.abs().sum() > 0,
    }


def test_loss_paqc_reaches_critic_and_augmented_encoder_only():
    g = _grads(make_loss(), "loss_paqc", batch())
    assert g == {"actor": False, "critic": True, "target": False, "clean_feature": False, "aug_feature": True}


def test_detach_options_open_the_documented_routes():
    g = _grads(make_loss(detach_clean_q=False), "loss_paqc", batch())
    assert g["clean_feature"] and g["aug_feature"] and not g["actor"]
    g = _grads(make_loss(detach_policy_action=False), "loss_paqc", batch())
    assert g["actor"] and not g["clean_feature"]


def test_other_terms_route_like_sac():
    loss = make_loss()
    g = _grads(loss, "loss_actor", batch())
    assert g["actor"] and not g["critic"] and not g["clean_feature"] and not g["aug_feature"]
    g = _grads(loss, "loss_qvalue", batch())
    assert g["critic"] and g["clean_feature"] and not g["actor"] and not g["aug_feature"] and not g["target"]


@torch.no_grad()
def test_svea_regresses_the_augmented_view_to_the_td_target():
    td = batch()
    svea = make_loss(consistency="svea", lmbda=0.5)
    out = svea(td.clone())
    swapped = td.clone()
    swapped["feature"] = td["feature_aug"]
    aug_as_clean = make_loss(consistency="none")(swapped)
    torch.testing.assert_close(out["loss_svea"], 0.5 * aug_as_clean["loss_qvalue"])


def test_set_keys_round_trip_with_nested_keys():
    key, aug = ("obs", "feat"), ("obs", "feat_aug")
    loss = make_loss(key=key)
    loss.set_keys(observation=key, observation_aug=aug)
    assert loss.tensor_keys.observation == key and loss.tensor_keys.observation_aug == aug
    assert aug in loss.in_keys
    out = loss(batch(obs=key, obs_aug=aug))
    assert torch.isfinite(out["loss_paqc"])
    loss.set_keys(observation_aug=None)  # back to the default
    assert loss.tensor_keys.observation_aug == "feature_aug"


def test_observation_key_must_be_read_by_the_networks():
    loss = make_loss()
    loss.set_keys(observation="pixels")
    with pytest.raises(KeyError, match="pixels"):
        loss(batch())


def test_bad_options_raise_with_the_value():
    for kw, match in [({"consistency": "qq"}, "qq"), ({"reduce_heads": "max"}, "max"), ({"lmbda": -1}, "-1"),
                      ({"clean_action": "next"}, "next"), ({"consistency": "svea", "clean_action": "policy"}, "svea")]:
        with pytest.raises(ValueError, match=match):
            make_loss(**kw)


def run_seeded(loss, td):
    torch.manual_seed(1)  # the actor's samples (next action, actor loss) draw from the global RNG
    return loss(td.clone())


@pytest.mark.parametrize("consistency", ["paqc", "q_orig", "svea", "none"])
@torch.no_grad()
def test_reduction_none_gives_per_sample_terms_whose_mean_and_sum_are_the_reduced_ones(consistency):
    td = batch()
    mean = run_seeded(make_loss(consistency=consistency, lmbda=0.5), td)
    per_sample = run_seeded(make_loss(consistency=consistency, lmbda=0.5, reduction="none",
                                      scalar_output_mode="exclude"), td)
    total = run_seeded(make_loss(consistency=consistency, lmbda=0.5, reduction="sum"), td)
    loss_keys = sorted(k for k, _ in mean.items() if k.startswith("loss_"))
    assert loss_keys == sorted(k for k, _ in per_sample.items() if k.startswith("loss_"))
    assert per_sample.batch_size == (N,)
    for k in loss_keys:
        assert per_sample[k].shape == (N,), k
        torch.testing.assert_close(per_sample[k].mean(), mean[k], msg=k)
        torch.testing.assert_close(total[k], per_sample[k].sum(), msg=k)
    assert "q_mean" not in per_sample  # scalars follow SACLoss's scalar_output_mode


@torch.no_grad()
def test_per_sample_paqc_is_eq5_row_by_row_and_priority_weights_apply():
    loss = make_loss(lmbda=0.5, reduction="none", scalar_output_mode="non_tensor")
    td = batch()
    out = loss(td.clone())
    gap = (q_heads(loss, td["feature"], td["action"]) - q_heads(loss, td["feature_aug"], mu(loss, td["feature_aug"])))
    torch.testing.assert_close(out["loss_paqc"], 0.5 * gap.pow(2).mean(0))
    assert float(out["q_gap"]) == pytest.approx(float(gap.abs().mean()), rel=1e-5)  # kept as a non-tensor entry
    weighted = td.clone()
    weighted["priority_weight"] = torch.arange(1.0, N + 1)
    torch.testing.assert_close(loss(weighted)["loss_paqc"], out["loss_paqc"] * weighted["priority_weight"])


def test_missing_augmented_view_names_the_key():
    with pytest.raises(KeyError, match="feature_aug"):
        make_loss()(batch().exclude("feature_aug"))
    assert "loss_qvalue" in make_loss(consistency="none")(batch().exclude("feature_aug"))


def test_out_keys_list_what_forward_returns():
    for consistency in ("paqc", "svea", "none"):
        loss = make_loss(consistency=consistency)
        assert set(loss.out_keys) == set(loss(batch()).keys()), consistency


def test_state_dict_round_trip():
    a, b = make_loss(), make_loss()
    with torch.no_grad():
        for p in a.parameters():
            p.add_(torch.randn_like(p))
    b.load_state_dict(a.state_dict())
    td = batch()
    torch.testing.assert_close(a(td.clone())["loss_paqc"], b(td.clone())["loss_paqc"])
