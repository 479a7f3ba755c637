"""A diverging run stops loudly: NaN or exploding losses name the term and the update, NaN actions the update."""

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded

from torchrl_pqda.agents import PixelSAC, SACConfig
from torchrl_pqda.runner.divergence import DivergenceError, FiniteActions, check_update


def small_agent(seed=0):
    torch.manual_seed(seed)
    return PixelSAC(Bounded(-1, 1, shape=(1,)), 9, 84, SACConfig(hidden_dim=16, num_filters=4, encoder_layers=1))


def test_nan_or_diverged_losses_and_nan_actions_stop_naming_the_term_and_update():
    check_update({"loss_qvalue": 3.6, "alpha": 0.1}, 12)
    with pytest.raises(DivergenceError, match="update 12: loss_qvalue is nan"):
        check_update({"loss_actor": 1.0, "loss_qvalue": float("nan")}, 12)
    with pytest.raises(DivergenceError, match=r"update 40: \|loss_qvalue\| = 1.7e\+23 exceeds checks.max_abs_loss"):
        check_update({"loss_qvalue": 1.7e23}, 40)
    check_update({"loss_qvalue": 1.7e23}, 40, max_abs_loss=None)  # null: no bound
    agent = small_agent()
    with torch.no_grad():
        for p in agent.actor.parameters():
            p.fill_(float("inf"))
    obs = TensorDict(pixels=torch.zeros(1, 9, 84, 84, dtype=torch.uint8), batch_size=[1])
    with pytest.raises(DivergenceError, match="non-finite action .* after update 3"):
        FiniteActions(agent.policy, updates=lambda: 3)(obs)
