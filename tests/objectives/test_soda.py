"""SODALoss: the reference's loss computed independently, its momentum update, gradient routes, keys, errors."""

import pytest
import torch
from tensordict import TensorDict
from torch import nn
from torchrl.objectives import SoftUpdate

from torchrl_pqda.modules.encoder import PixelEncoder
from torchrl_pqda.objectives.soda import SODALoss

N, C, S = 6, 9, 16


def encoder():
    torch.manual_seed(0)
    return PixelEncoder(C, S, num_layers=2, num_filters=4, feature_dim=8)  # convs -> 4 * 5 * 5 = 100 features


class Trunk(nn.Module):
    """The encoder's conv trunk (scaling + convs), without its Linear/LayerNorm head: what SODA shares."""

    def __init__(self, enc):
        super().__init__()
        self.convs = enc.convs

    def forward(self, pixels):
        return self.convs(pixels.float() / 255.0 - 0.5)


def make(projection_dim=5, **kw):
    enc = encoder()
    torch.manual_seed(1)
    return enc, SODALoss(Trunk(enc), trunk_dim=100, projection_dim=projection_dim, **kw)


def views(seed=0):
    g = torch.Generator().manual_seed(seed)
    pix = lambda: torch.randint(0, 256, (N, C, S, S), dtype=torch.uint8, generator=g)
    return TensorDict(pixels=pix(), pixels_aug=pix(), batch_size=[N])


def mlp(x, params, prefix):
    """Linear -> BatchNorm1d (training mode: batch statistics, biased variance) -> ReLU -> Linear, by hand."""
    w = lambda name: params[tuple(prefix) + tuple(name.split("."))]
    z = x @ w("0.weight").T + w("0.bias")
    z = (z - z.mean(0)) / torch.sqrt(z.var(0, unbiased=False) + 1e-5) * w("1.weight") + w("1.bias")
    return z.clamp(min=0) @ w("3.weight").T + w("3.bias")


def normalize(x):
    return x / x.norm(dim=1, keepdim=True).clamp(min=1e-12)


def reference_loss(loss, trunk, td):
    """SODA.compute_soda_loss: F.mse_loss(n(predictor(aug)), n(predictor_target.encoder(clean)))."""
    online, target = loss.encoder_network_params, loss.target_encoder_network_params
    pred_params = {tuple(k.split(".")): v for k, v in loss.predictor.state_dict().items()}
    with target["0"].to_module(trunk):
        h1 = mlp(trunk(td["pixels"]), target, ["1"])
    with online["0"].to_module(trunk):
        h0 = mlp(mlp(trunk(td["pixels_aug"]), online, ["1"]), pred_params, [])
    return (normalize(h0) - normalize(h1)).pow(2).mean()


def test_loss_matches_the_reference_formula():
    _, loss = make()
    momentum = SoftUpdate(loss, tau=0.005)
    with torch.no_grad():  # make the target differ from the online branch, as it does after training
        for p in loss.encoder_network_params.values(True, True):
            if isinstance(p, nn.Parameter):
                p.add_(0.1 * torch.randn_like(p))
        momentum.step()
    td = views()
    torch.testing.assert_close(loss(td.clone())["loss_soda"], reference_loss(loss, Trunk(encoder()), td))


def test_momentum_update_is_an_ema_of_the_parameters_only():
    _, loss = make()
    momentum = SoftUpdate(loss, tau=0.005)
    target0 = loss.target_encoder_network_params.clone()
    for k, v in loss.encoder_network_params.items(True, True):  # starts as a copy
        assert torch.equal(v.data, target0[k]) and v.data_ptr() != target0[k].data_ptr()
    opt = torch.optim.SGD(loss.parameters(), lr=0.5)
    loss(views())["loss_soda"].backward()
    opt.step()
    loss(views(1))  # BatchNorm in training mode updates running statistics (online and target branches)
    target1 = loss.target_encoder_network_params.clone()
    momentum.step()
    for k, online in loss.encoder_network_params.items(True, True):
        new = loss.target_encoder_network_params[k]
        if isinstance(online, nn.Parameter):
            torch.testing.assert_close(new, 0.995 * target0[k] + 0.005 * online.data)
            assert not torch.equal(new, online.data)
        else:  # BatchNorm buffers: not averaged (the reference's soft_update_params loops over parameters)
            assert torch.equal(new, target1[k])


def _grads(loss, enc, td):
    for p in [*enc.parameters(), *loss.parameters()]:
        p.grad = None
    td = td.clone()
    td["pixels"], td["pixels_aug"] = (td[k].float().requires_grad_(True) for k in ("pixels", "pixels_aug"))
    loss(td)["loss_soda"].backward()
    hit = lambda ps: any(p.grad is not None and p.grad.abs().sum() > 0 for p in ps)
    return {
        "trunk": hit(enc.convs.parameters()),
        "encoder_head": hit(enc.head.parameters()),
        "projection": hit(loss.encoder_network_params["1"].values(True, True)),
        "predictor": hit(loss.predictor.parameters()),
        "target": any(p.grad is not None for p in loss.target_encoder_network_params.values(True, True)),
        "clean_view": td["pixels"].grad is not None,
        "aug_view": td["pixels_aug"].grad is not None and td["pixels_aug"].grad.abs().sum() > 0,
    }


def test_gradient_reaches_the_shared_trunk_projection_and_predictor_only():
    enc, loss = make()
    assert _grads(loss, enc, views()) == {"trunk": True, "encoder_head": False, "projection": True,
                                          "predictor": True, "target": False, "clean_view": False, "aug_view": True}


def test_the_trunk_is_shared_not_copied():
    enc, loss = make()
    trunk_params = set(map(id, enc.convs.parameters()))
    assert trunk_params <= set(map(id, loss.parameters()))
    assert not trunk_params & set(map(id, loss.target_encoder_network_params.values(True, True)))


def test_reductions_and_leading_dims():
    _, loss = make(reduction="none")
    td = views()
    per_sample = loss(td.clone())["loss_soda"]
    assert per_sample.shape == (N,)
    _, mean = make()
    torch.testing.assert_close(mean(td.clone())["loss_soda"], per_sample.mean())
    td2 = td.reshape(2, 3)
    assert loss(td2)["loss_soda"].shape == (2, 3)


def test_set_keys_and_bad_inputs():
    _, loss = make()
    loss.set_keys(pixels="obs", pixels_aug=("aug", "obs"))
    assert loss.in_keys == ["obs", ("aug", "obs")]
    td = views()
    with pytest.raises(KeyError, match="obs"):
        loss(td)
    td2 = TensorDict(obs=td["pixels"], aug=TensorDict(obs=td["pixels_aug"], batch_size=[N]), batch_size=[N])
    assert torch.isfinite(loss(td2)["loss_soda"])
    loss.set_keys(pixels=None, pixels_aug=None)
    bad = views().set("pixels_aug", torch.zeros(N, C, S + 1, S + 1, dtype=torch.uint8))
    with pytest.raises(ValueError, match="same shape"):
        loss(bad)
    for kw, match in [({"trunk_dim": 0}, "trunk_dim"), ({"projection_dim": 2.5}, "2.5"), ({"reduction": "max"}, "max")]:
        args = {"trunk_dim": 100, **kw}
        with pytest.raises(ValueError, match=match):
            SODALoss(Trunk(encoder()), **args)
