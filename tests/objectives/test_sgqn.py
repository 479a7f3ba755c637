"""SGQN's pieces against the reference's formulas, computed independently: guided-backprop attribution, the
quantile mask (shape, per sample), the masked view, the Q-consistency term, the attribution-prediction loss, and
the gradient route of each term."""

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from tensordict import TensorDict
from torch import nn
from torchrl.data import Bounded

from torchrl_pqda.modules.attribution_predictor import AttributionDecoder
from torchrl_pqda.modules.encoder import PixelEncoder
from torchrl_pqda.modules.heads import make_actor, make_qvalue
from torchrl_pqda.objectives import PAQCLoss
from torchrl_pqda.objectives.attribution import AttributionMask, attribution_mask, guided_backprop
from torchrl_pqda.objectives.sgqn import SGQNAttributionLoss
from torchrl_pqda.transforms.sgqn_view import SGQNMaskedView

N, K, S = 4, 3, 16
SPEC = Bounded(-1, 1, shape=(2,))


def frames(seed=0, n=N):
    g = torch.Generator().manual_seed(seed)
    return torch.randint(0, 256, (n, 3 * K, S, S), dtype=torch.uint8, generator=g)


class MLPQ(nn.Module):
    """Q(obs, a) = w3 . relu(W2 relu(W1 [obs/255, a])): small enough to backpropagate by hand."""

    def __init__(self, obs_dim, act_dim=2, hidden=16):
        super().__init__()
        torch.manual_seed(0)
        self.l1, self.l2, self.l3 = nn.Linear(obs_dim + act_dim, hidden), nn.Linear(hidden, hidden), nn.Linear(hidden, 1)
        self.r1, self.r2 = nn.ReLU(), nn.ReLU()

    def forward(self, obs, action):
        x = torch.cat([obs.flatten(1) / 255.0, action], -1)
        return self.l3(self.r2(self.l2(self.r1(self.l1(x)))))


def guided_by_hand(q, obs, action):
    """Guided backprop written out: at each ReLU the gradient is (grad_out * 1[pre > 0]) clamped at 0."""
    x = torch.cat([obs.flatten(1).float() / 255.0, action], -1)
    z1 = x @ q.l1.weight.T + q.l1.bias
    z2 = z1.clamp(min=0) @ q.l2.weight.T + q.l2.bias
    g = q.l3.weight.expand(len(x), -1)  # dQ/d relu(z2)
    g = (g * (z2 > 0)).clamp(min=0) @ q.l2.weight
    g = (g * (z1 > 0)).clamp(min=0) @ q.l1.weight
    return (g[:, : obs[0].numel()] / 255.0).view(obs.shape)


def test_guided_backprop_matches_the_rule_written_out():
    obs, action = frames(), torch.rand(N, 2) * 2 - 1
    q = MLPQ(obs[0].numel())
    with torch.no_grad():
        expected = guided_by_hand(q, obs, action)
    got = guided_backprop(q, obs, action)
    torch.testing.assert_close(got, expected)
    x = obs.float().requires_grad_(True)
    (plain,) = torch.autograd.grad(q(x, action).sum(), x)
    assert not torch.allclose(got, plain)  # guided is not the plain gradient ...
    assert all(p.grad is None for p in q.parameters())  # ... touches no parameter's .grad
    (again,) = torch.autograd.grad(q(x, action).sum(), x)
    torch.testing.assert_close(again, plain)  # ... and leaves no hook behind


def test_attribution_is_per_sample():
    obs, action = frames(), torch.rand(N, 2)
    q = MLPQ(obs[0].numel())
    batch = guided_backprop(q, obs, action)
    one = torch.cat([guided_backprop(q, obs[i : i + 1], action[i : i + 1]) for i in range(N)])
    torch.testing.assert_close(batch, one)


def test_attribution_mask_matches_numpy_quantiles_per_sample_and_frame():
    g = torch.Generator().manual_seed(3)
    attr = torch.randn(N, 3 * K, S, S, generator=g)
    mask = attribution_mask(attr, 0.9)
    assert mask.shape == (N, K, S, S) and mask.dtype == torch.bool
    a = attr.abs().numpy()
    for i in range(N):
        for f in range(K):
            frame = a[i, 3 * f : 3 * f + 3].max(0)
            expected = frame >= np.quantile(frame.ravel(), 0.9)  # numpy's default: linear interpolation
            assert np.array_equal(mask[i, f].numpy(), expected), (i, f)
    assert abs(mask.float().mean().item() - 0.1) < 0.01


def test_attribution_mask_thresholds_each_sample_on_its_own():
    attr = torch.rand(N, 3 * K, S, S)
    scaled = attr.clone()
    scaled[0] *= 100.0  # one sample with much larger attributions
    torch.testing.assert_close(attribution_mask(scaled, 0.95), attribution_mask(attr, 0.95))
    assert (attribution_mask(attr, 0.95).flatten(2).sum(-1) == round(0.05 * S * S)).all()  # per sample, per frame


def test_attribution_mask_module_writes_a_buffer_shaped_uint8_mask():
    obs, action = frames(), torch.rand(N, 2)
    q = MLPQ(obs[0].numel())
    td = AttributionMask(q, quantile=0.98)(TensorDict(pixels=obs, action=action, batch_size=[N]))
    assert td["attribution_mask"].dtype == torch.uint8 and td["attribution_mask"].shape == (N, K, S, S)
    expected = attribution_mask(guided_backprop(q, obs, action), 0.98)
    assert torch.equal(td["attribution_mask"].bool(), expected)
    as_function = AttributionMask(lambda pixels, a: q(pixels, a), quantile=0.98, modules=[q])
    assert torch.equal(as_function(td.clone())["attribution_mask"], td["attribution_mask"])
    assert not list(as_function.parameters()) and not list(AttributionMask(q).parameters())  # held, not owned
    with pytest.raises(ValueError, match="nn.ReLU"):
        guided_backprop(nn.Linear(3, 1), torch.zeros(1, 3))
    with pytest.raises(ValueError, match="modules="):
        AttributionMask(lambda pixels, a: q(pixels, a))
    with pytest.raises(ValueError, match="1.5"):
        attribution_mask(torch.zeros(1, 3, 4, 4), 1.5)


def test_masked_view_keeps_salient_pixels_and_fills_the_rest_with_one_value():
    obs = frames()
    mask = (torch.rand(N, K, S, S) < 0.3).to(torch.uint8)
    out = SGQNMaskedView(in_keys=["pixels", "mask"], seed=0)(TensorDict(pixels=obs, mask=mask, batch_size=[N]))
    view = out["pixels_masked"]
    keep = mask.bool().repeat_interleave(3, dim=1)  # frame f's mask covers channels 3f, 3f+1, 3f+2
    assert view.dtype == torch.uint8 and torch.equal(view[keep], obs[keep])
    fill = view[~keep].unique()
    assert fill.numel() == 1 and obs.min() <= fill.item() <= obs.max()  # U(batch min, batch max), one per batch
    fills = {SGQNMaskedView(in_keys=["pixels", "mask"], seed=s)(
        TensorDict(pixels=obs, mask=mask, batch_size=[N]))["pixels_masked"][~keep][0].item() for s in range(5)}
    assert len(fills) > 1
    with pytest.raises(ValueError, match="mask"):
        SGQNMaskedView(in_keys=["pixels", "mask"])(TensorDict(pixels=obs, mask=mask[:, :1], batch_size=[N]))


# ---------------------------------------------------------------------------------- the Q-consistency term
def consistency_loss(**kw):
    torch.manual_seed(0)
    loss = PAQCLoss(make_actor(SPEC, 8, 16), make_qvalue(SPEC, 8, 16), loss_function="l2",
                    consistency="q_orig", detach_clean_q=False, lmbda=1.0, **kw)
    loss.make_value_estimator(gamma=0.99)
    return loss


def feature_batch(seed=0):
    g = torch.Generator().manual_seed(seed)
    nxt = TensorDict(feature=torch.randn(N, 8, generator=g), reward=torch.randn(N, 1, generator=g),
                     done=torch.zeros(N, 1, dtype=torch.bool), terminated=torch.zeros(N, 1, dtype=torch.bool),
                     batch_size=[N])
    return TensorDict(feature=torch.randn(N, 8, generator=g), feature_aug=torch.randn(N, 8, generator=g),
                      action=torch.rand(N, 2, generator=g) * 2 - 1, next=nxt, batch_size=[N])


def q_head(loss, i, feature, action):
    with loss.qvalue_network_params[i].to_module(loss.qvalue_network):
        return loss.qvalue_network.module(feature, action)


@torch.no_grad()
def test_consistency_is_sgqns_half_sum_of_mses():
    loss, td = consistency_loss(), feature_batch()
    out = loss(td.clone())
    q = [q_head(loss, i, td["feature"], td["action"]) for i in (0, 1)]
    q_masked = [q_head(loss, i, td["feature_aug"], td["action"]) for i in (0, 1)]
    expected = 0.5 * (F.mse_loss(q[0], q_masked[0]) + F.mse_loss(q[1], q_masked[1]))  # SGSAC.update_critic
    torch.testing.assert_close(out["loss_q_orig"], expected)


def test_consistency_route_reaches_the_critic_through_both_views_not_the_actor():
    loss, td = consistency_loss(), feature_batch()
    td["feature"].requires_grad_(True)
    td["feature_aug"].requires_grad_(True)
    loss(td)["loss_q_orig"].backward()
    hit = lambda ps: any(p.grad is not None and p.grad.abs().sum() > 0 for p in ps)
    assert hit(loss.qvalue_network_params.values(True, True))
    assert not hit(loss.actor_network_params.values(True, True))
    assert td["feature"].grad.abs().sum() > 0 and td["feature_aug"].grad.abs().sum() > 0  # both sides, as SGQN


# ------------------------------------------------------------------------------ the attribution prediction
def aux_loss(**kw):
    torch.manual_seed(0)
    enc = PixelEncoder(3 * K, S, num_layers=2, num_filters=4, feature_dim=8)
    return SGQNAttributionLoss(enc, AttributionDecoder(8, 2, out_channels=3 * K, image_size=S), **kw)


def aux_batch(seed=0):
    g = torch.Generator().manual_seed(seed)
    return TensorDict(pixels_overlay=frames(seed), action=torch.rand(N, 2, generator=g),
                      attribution_mask=(torch.rand(N, K, S, S, generator=g) < 0.1).to(torch.uint8), batch_size=[N])


@torch.no_grad()
def test_attribution_loss_is_bce_against_the_mask_repeated_per_frame():
    loss, td = aux_loss(), aux_batch()
    logits = loss.decoder(loss.encoder(td["pixels_overlay"]), td["action"])
    y = torch.cat([td["attribution_mask"][:, f : f + 1].float().repeat(1, 3, 1, 1) for f in range(K)], 1)
    p = torch.sigmoid(logits.double())
    expected = -(y * torch.log(p) + (1 - y) * torch.log(1 - p)).mean()
    torch.testing.assert_close(loss(td)["loss_attribution"].double(), expected, rtol=1e-5, atol=1e-6)
    per_sample = aux_loss(reduction="none")(td)["loss_attribution"]
    assert per_sample.shape == (N,)
    torch.testing.assert_close(per_sample.mean(), loss(td)["loss_attribution"])


def test_attribution_loss_reaches_encoder_and_decoder_only():
    loss, td = aux_loss(), aux_batch()
    q_head_params = make_qvalue(SPEC, 8, 16).parameters()  # a network the loss does not own
    td["action"].requires_grad_(True)
    loss(td)["loss_attribution"].backward()
    hit = lambda ps: any(p.grad is not None and p.grad.abs().sum() > 0 for p in ps)
    assert hit(loss.encoder.convs.parameters()) and hit(loss.encoder.head.parameters())
    assert hit(loss.decoder.parameters())
    assert td["action"].grad is None  # the action is detached, as in compute_attribution_loss
    assert not hit(q_head_params)
    assert {id(p) for p in loss.parameters()} == {id(p) for p in [*loss.encoder.parameters(),
                                                                  *loss.decoder.parameters()]}


def test_gmm_swap_is_a_key_change():
    loss, td = aux_loss(), aux_batch()
    td["mask"] = td.pop("attribution_mask")
    with pytest.raises(KeyError, match="attribution_mask"):
        loss(td.clone())
    loss.set_keys(mask="mask")
    assert torch.isfinite(loss(td)["loss_attribution"])
    bad = td.clone().set("mask", td["mask"][:, :1])
    with pytest.raises(ValueError, match="k, H, W"):
        loss(bad)


@pytest.mark.parametrize("q", [0.0, 0.05, 0.5, 0.9, 0.98, 1.0])
def test_row_quantile_is_torch_quantile(q):
    from torchrl_pqda.objectives.attribution import row_quantile

    x = torch.randn(5, 3, 101)
    torch.testing.assert_close(row_quantile(x, q), torch.quantile(x, q, dim=-1))
    torch.testing.assert_close(row_quantile(x[..., :2], q), torch.quantile(x[..., :2], q, dim=-1))
