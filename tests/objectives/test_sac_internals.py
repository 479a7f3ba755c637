"""The private SACLoss members PAQCLoss reaches (objectives/_sac_internals.py) still do what it assumes: together
they rebuild torchrl's own ``SACLoss.qvalue_v2_loss`` exactly, for every reduction."""

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded
from torchrl.objectives import SACLoss
from torchrl.objectives.utils import distance_loss

from torchrl_pqda.modules.heads import make_actor, make_qvalue
from torchrl_pqda.objectives import _sac_internals as sac

SPEC = Bounded(-1, 1, shape=(2,))
N = 5


def batch():
    g = torch.Generator().manual_seed(0)
    nxt = TensorDict(feature=torch.randn(N, 8, generator=g), reward=torch.randn(N, 1, generator=g),
                     done=torch.zeros(N, 1, dtype=torch.bool),
                     terminated=torch.tensor([[False], [True], [False], [False], [False]]), batch_size=[N])
    return TensorDict(feature=torch.randn(N, 8, generator=g), action=torch.rand(N, 2, generator=g) * 2 - 1,
                      priority_weight=torch.rand(N, generator=g), next=nxt, batch_size=[N])


@pytest.mark.parametrize("reduction", ["mean", "sum", "none"])
@torch.no_grad()
def test_adapter_rebuilds_sacs_own_critic_loss(reduction):
    torch.manual_seed(0)
    loss = SACLoss(make_actor(SPEC, 8, 16), make_qvalue(SPEC, 8, 16), loss_function="l2", reduction=reduction,
                   scalar_output_mode="exclude" if reduction == "none" else None)
    loss.make_value_estimator(gamma=0.9)
    td = batch()
    torch.manual_seed(1)
    expected, metadata = loss.qvalue_v2_loss(td.clone())
    torch.manual_seed(1)  # the TD target draws the next action from the global RNG
    target = sac.td_target(loss, td.clone())
    q = sac.twin_q(loss, td)
    got = sac.reduce(loss, distance_loss(q, target.expand_as(q), loss_function="l2").sum(0), td)
    torch.testing.assert_close(got, expected)
    torch.testing.assert_close((q - target).abs().max(0)[0], metadata["td_error"])
    assert q.shape == (2, N) and target.shape == (N,)


@torch.no_grad()
def test_twin_q_is_each_head_in_turn():
    loss = SACLoss(make_actor(SPEC, 8, 16), make_qvalue(SPEC, 8, 16))
    td = batch()
    q = sac.twin_q(loss, td)
    for i in range(2):
        with loss.qvalue_network_params[i].to_module(loss.qvalue_network):
            torch.testing.assert_close(q[i], loss.qvalue_network(td.clone())["state_action_value"].squeeze(-1))
    target_q = sac.twin_q(loss, td, loss.target_qvalue_network_params)
    torch.testing.assert_close(target_q, q)  # targets start as copies of the heads


def test_a_missing_member_names_the_adapter():
    with pytest.raises(AttributeError, match="_sac_internals.py"):
        sac._member(SACLoss(make_actor(SPEC, 8, 16), make_qvalue(SPEC, 8, 16)), "_no_such_member")
