"""Agent regression: two updates of a seeded pixel SAC agent give the metrics and weights recorded at commit
eebd2c7 (before the agent moved out of ``modules/``), so the move changed no behaviour; with the SAC details of
that time (``LEGACY_CONFIG``; DMControl-GB's are the defaults now), which stay reachable by config."""

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded

from torchrl_pqda.agents import PixelSAC, SACConfig
from torchrl_pqda.agents.pixel_sac import LEGACY_CONFIG

SPEC = Bounded(-1, 1, shape=(2,))

RECORDED = {
    "paqc": (
        [{"loss_actor": -0.12776672840118408, "loss_qvalue": 1.443875789642334, "loss_alpha": -7.883728504180908,
          "alpha": 0.09999999403953552, "entropy": 1.4238595962524414, "q_mean": -0.004489685408771038,
          "q_aug_mean": 0.023108243942260742, "q_gap": 0.05123811587691307, "loss_paqc": 0.003974885679781437},
         {"loss_actor": -0.256712406873703, "loss_qvalue": 0.6560519337654114, "loss_alpha": -7.647594451904297,
          "alpha": 0.09999999403953552, "entropy": 1.3213082551956177, "q_mean": 0.1416611224412918,
          "q_aug_mean": 0.14679722487926483, "q_gap": 0.006519135553389788, "loss_paqc": 7.487930270144716e-05}],
        -581.0066795709013,
    ),
    "none": (
        [{"loss_actor": -0.12776672840118408, "loss_qvalue": 1.443875789642334, "loss_alpha": -7.883728504180908,
          "alpha": 0.09999999403953552, "entropy": 1.4238595962524414, "q_mean": -0.004489683546125889},
         {"loss_actor": -0.2549726963043213, "loss_qvalue": 0.6545657515525818, "loss_alpha": -7.649583339691162,
          "alpha": 0.09999999403953552, "entropy": 1.3221718072891235, "q_mean": 0.14238178730010986}],
        -597.9009160704974,
    ),
}


def fake_batch(n=8, seed=0):
    g = torch.Generator().manual_seed(seed)
    pix = lambda: torch.randint(0, 256, (n, 9, 84, 84), dtype=torch.uint8, generator=g)
    return TensorDict(
        pixels=pix(), pixels_aug=pix(), action=torch.rand(n, 2, generator=g) * 2 - 1,
        next=TensorDict(pixels=pix(), reward=torch.rand(n, 1, generator=g),
                        done=torch.zeros(n, 1, dtype=torch.bool), terminated=torch.zeros(n, 1, dtype=torch.bool),
                        batch_size=[n]),
        batch_size=[n],
    )


@pytest.mark.parametrize("consistency", sorted(RECORDED))
def test_two_updates_match_the_recorded_agent(consistency):
    torch.manual_seed(3)
    views = {"pixels": "feature", "pixels_aug": "feature_aug"}
    agent = PixelSAC(SPEC, 9, 84, SACConfig(hidden_dim=32, encoder_layers=2, consistency=consistency, views=views,
                                             **LEGACY_CONFIG))
    metrics = [agent.update(fake_batch(seed=s)) for s in (0, 1)]
    expected_metrics, expected_checksum = RECORDED[consistency]
    added = {"q_gap_view", "q_gap_action"} if consistency == "paqc" else set()  # diagnostics logged since
    for got, expected in zip(metrics, expected_metrics):
        assert set(got) == set(expected) | added
        assert {k: got[k] for k in expected} == pytest.approx(expected, rel=1e-5, abs=1e-7)
    # every weight after the updates: online and target encoder, actor, twin Q and their targets, log alpha
    states = [agent.encoder.state_dict(), agent.target_encoder.state_dict(), agent.loss.state_dict()]
    checksum = sum(float(v.double().sum()) for sd in states for v in sd.values() if v.is_floating_point())
    # 1e-5 as for the metrics: float32 round-off of two Adam steps moves the sum by 1.5e-6 on another CPU (an EPYC
    # here gave -581.00579 against the recorded -581.00668, the old code as the new), a real change by far more
    assert checksum == pytest.approx(expected_checksum, rel=1e-5)
