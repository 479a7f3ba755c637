"""PAQCLoss regression: the loss values and gradients recorded (commit eebd2c7, before PAQCLoss was rebuilt on
``SACLoss.forward``) on a fixed seeded batch with seeded networks, for every consistency mode.

The numbers were printed by the loop of :func:`run` on the implementation of that commit; any rewrite of the
loss must give the same values (float32 round-off only).
"""

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded

from torchrl_pqda.modules.heads import make_actor, make_qvalue
from torchrl_pqda.objectives import PAQCLoss

SPEC = Bounded(-1, 1, shape=(2,))
N = 6

RECORDED = {
    ("paqc", "mean"): {
        "loss_actor": -0.2952719032764435, "loss_qvalue": 1.0120759010314941, "loss_alpha": -7.926246643066406,
        "alpha": 0.09999999403953552, "entropy": 1.442325472831726, "q_mean": 0.17355561256408691,
        "q_aug_mean": 0.18304646015167236, "q_gap": 0.044415611773729324, "loss_paqc": 0.0021781641989946365,
        "grad_actor": 0.09991231560707092, "grad_qvalue": 0.5475211143493652, "grad_feature": 0.05169786885380745,
        "grad_feature_aug": 0.0021298411302268505, "td_error_sum": 3.9516420364379883,
    },
    ("q_orig", "mean"): {
        "loss_actor": -0.2952719032764435, "loss_qvalue": 1.0120759010314941, "loss_alpha": -7.926246643066406,
        "alpha": 0.09999999403953552, "entropy": 1.442325472831726, "q_mean": 0.17355561256408691,
        "q_aug_mean": 0.1842690259218216, "q_gap": 0.04419988393783569, "loss_q_orig": 0.0024315654300153255,
        "grad_actor": 0.09991231560707092, "grad_qvalue": 0.547088086605072, "grad_feature": 0.05169786885380745,
        "grad_feature_aug": 0.0021599680185317993, "td_error_sum": 3.9516420364379883,
    },
    ("svea", "mean"): {
        "loss_actor": -0.2952719032764435, "loss_qvalue": 1.0120759010314941, "loss_alpha": -7.926246643066406,
        "alpha": 0.09999999403953552, "entropy": 1.442325472831726, "q_mean": 0.17355561256408691,
        "q_aug_mean": 0.1842690259218216, "q_gap": 0.04419988393783569, "loss_svea": 0.791670560836792,
        "grad_actor": 0.09991231560707092, "grad_qvalue": 0.5937786102294922, "grad_feature": 0.05169786885380745,
        "grad_feature_aug": 0.041325945407152176, "td_error_sum": 3.9516420364379883,
    },
    ("none", "mean"): {
        "loss_actor": -0.2952719032764435, "loss_qvalue": 1.0120759010314941, "loss_alpha": -7.926246643066406,
        "alpha": 0.09999999403953552, "entropy": 1.442325472831726, "q_mean": 0.1735556274652481,
        "grad_actor": 0.09991231560707092, "grad_qvalue": 0.5540950894355774, "grad_feature": 0.05169786885380745,
        "grad_feature_aug": 0.0, "td_error_sum": 3.9516420364379883,
    },
    ("paqc", "min"): {
        "loss_actor": -0.2952719032764435, "loss_qvalue": 1.0120759010314941, "loss_alpha": -7.926246643066406,
        "alpha": 0.09999999403953552, "entropy": 1.442325472831726, "q_mean": 0.17355561256408691,
        "q_aug_mean": 0.18304646015167236, "q_gap": 0.044415611773729324, "loss_paqc": 0.0018356103682890534,
        "grad_actor": 0.09991231560707092, "grad_qvalue": 0.5466036200523376, "grad_feature": 0.05169786885380745,
        "grad_feature_aug": 0.0018207525135949254, "td_error_sum": 3.9516420364379883,
    },
}


def seeded_batch() -> TensorDict:
    g = torch.Generator().manual_seed(2024)
    terminated = torch.tensor([[False], [False], [True], [False], [False], [False]])
    nxt = TensorDict({"feature": torch.randn(N, 8, generator=g), "reward": torch.randn(N, 1, generator=g),
                      "done": torch.zeros(N, 1, dtype=torch.bool), "terminated": terminated}, batch_size=[N])
    return TensorDict({"feature": torch.randn(N, 8, generator=g), "feature_aug": torch.randn(N, 8, generator=g),
                       "action": torch.rand(N, 2, generator=g) * 2 - 1, "next": nxt}, batch_size=[N])


def seeded_loss(consistency: str, reduce_heads: str, **kw) -> PAQCLoss:
    torch.manual_seed(7)
    loss = PAQCLoss(make_actor(SPEC, 8, 16), make_qvalue(SPEC, 8, 16), consistency=consistency, lmbda=0.7,
                    loss_function="l2", alpha_init=0.1, action_spec=SPEC, reduce_heads=reduce_heads, **kw)
    loss.make_value_estimator(gamma=0.99)
    return loss


def run(consistency: str, reduce_heads: str) -> dict[str, float]:
    """Every output entry, then the gradient norms of the summed ``loss_*`` entries and the priority."""
    loss = seeded_loss(consistency, reduce_heads)
    td = seeded_batch()
    for k in ("feature", "feature_aug"):
        td[k].requires_grad_(True)
    torch.manual_seed(11)  # the actor's samples (next action, actor loss) draw from the global RNG
    out = loss(td)
    sum(v for k, v in out.items() if k.startswith("loss_")).backward()
    norm = lambda ps: float(torch.stack([p.grad.norm() for p in ps]).norm())
    aug_grad = td["feature_aug"].grad
    return {
        **{k: float(v.detach()) for k, v in out.items()},
        "grad_actor": norm(loss.actor_network_params.values(True, True)),
        "grad_qvalue": norm(loss.qvalue_network_params.values(True, True)),
        "grad_feature": float(td["feature"].grad.norm()),
        "grad_feature_aug": 0.0 if aug_grad is None else float(aug_grad.norm()),
        "td_error_sum": float(td["td_error"].sum()),
    }


@pytest.mark.parametrize("case", sorted(RECORDED), ids=lambda c: "-".join(c))
def test_loss_values_match_the_recorded_implementation(case):
    got = run(*case)
    added = {"q_gap_view", "q_gap_action"} if case[0] == "paqc" else set()  # diagnostics logged since
    assert set(got) == set(RECORDED[case]) | added
    for key, expected in RECORDED[case].items():
        assert got[key] == pytest.approx(expected, rel=1e-5, abs=1e-7), key
