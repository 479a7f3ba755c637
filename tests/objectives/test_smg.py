"""SMG: networks, loss terms, mask, augmentation and view choice against the reference's formulas, computed here
independently (``DinoMini00/SMG``: ``src/algorithms/modules.py``, ``smg.py``, ``augmentations.py``), and the
gradient route of every term."""

import pytest
import torch
import torch.nn.functional as F
from tensordict import TensorDict
from torchrl.data import Bounded

from torchrl_pqda.data import BackgroundSource
from torchrl_pqda.modules import PixelEncoder
from torchrl_pqda.modules.heads import make_actor, make_qvalue
from torchrl_pqda.modules.smg import SMGModel
from torchrl_pqda.objectives import PAQCLoss, SMGLoss
from torchrl_pqda.transforms import AttributionAugmentation, RandomViewChoice

N, K, HW, FEAT, A = 3, 3, 28, 16, 2  # small frames keep the decoders cheap; the layout is the same at 84
SCRIPT = {"recon_coef": 1.0, "mask_coef": 1.0, "back_coef": 2.0, "action_coef": 1.0, "fore_coef": 0.1}  # smg.sh
RHO = 0.06  # --mask_percentage in scripts/smg.sh


def make_model(learn_mask=True, seed=0):
    torch.manual_seed(seed)
    encoder = PixelEncoder(3 * K, HW, num_layers=2, num_filters=8, feature_dim=FEAT)
    return SMGModel(encoder, FEAT, A, frames=K, image_size=HW, hidden_dim=32, learn_mask=learn_mask)


def pixels(g):
    return torch.randint(0, 256, (N, 3 * K, HW, HW), dtype=torch.uint8, generator=g)


def batch(seed=0, float_pixels=False):
    g = torch.Generator().manual_seed(seed)
    td = TensorDict(
        pixels=pixels(g), pixels_attrib=pixels(g), background=pixels(g), pixels_aug=pixels(g),
        action=torch.rand(N, A, generator=g) * 2 - 1, mask=(torch.rand(N, K, HW, HW, generator=g) > 0.7).to(torch.uint8),
        next=TensorDict(pixels=pixels(g), batch_size=[N]), batch_size=[N],
    )
    if float_pixels:  # float frames can carry a gradient, to see where each term sends one
        for key in ("pixels", "pixels_aug", "pixels_attrib", ("next", "pixels")):
            td[key] = td[key].float().requires_grad_(True)
    return td


# ----------------------------------------------------------------- the reference's forward, written out again
def ref_aux_head(head, feature):
    # AuxHead: proj(x).view(-1, emb_dim), then ReLU
    return F.relu(F.linear(feature, head.proj.weight, head.proj.bias).view(-1, feature.shape[-1]))


def ref_decoder(dec, x):
    # ImageMaskDecoder / ImageDecoder: proj -> view(-1, 32, 21, 21) (84 / 4 = 21) -> relu -> conv1 -> x2 -> relu -> conv2 -> x2
    # -> relu -> 255 * sigmoid(conv3) (and sigmoid(conv4), expanded to the image's 3 channels)
    # (our conv3 holds conv3's 3 output channels, then conv4's one)
    x = F.relu(F.linear(x, dec.proj.weight, dec.proj.bias).view(-1, 32, HW // 4, HW // 4))
    x = F.conv2d(x, dec.conv1.weight, dec.conv1.bias, padding=1)
    x = F.relu(F.interpolate(x, scale_factor=2))
    x = F.conv2d(x, dec.conv2.weight, dec.conv2.bias, padding=1)
    x = F.relu(F.interpolate(x, scale_factor=2))
    w, b = dec.conv3.weight, dec.conv3.bias
    image = torch.sigmoid(F.conv2d(x, w[:3], b[:3], padding=1)) * 255
    if not dec.with_mask:
        return image, None
    return image, torch.sigmoid(F.conv2d(x, w[3:], b[3:], padding=1)).expand(image.shape)


def ref_predictor(m, x):
    # CoPredictor.forward: (fore, back, mask, recon), each viewed as (B, 9, 84, 84)
    fore, mask = ref_decoder(m.fore_decoder, ref_aux_head(m.fore_head, m.fore_encoder(x)))
    back, _ = ref_decoder(m.back_decoder, ref_aux_head(m.back_head, m.back_encoder(x)))
    recon = fore * mask + back * (1 - mask)
    shape = (x.shape[0], 3 * K, HW, HW)
    return fore.view(shape), back.view(shape), mask.reshape(shape), recon.view(shape)


def ref_losses(m, td):
    """SMG.update_aux's five terms (unweighted), as smg.py computes them."""
    obs, l1 = td["pixels"].float(), torch.nn.L1Loss()
    shape = obs.shape
    fore, _, mask, recon = ref_predictor(m, obs)
    out = {"recon": l1(recon, obs)}
    quantile = torch.sum(mask, dim=(-1, -2)) / (HW * HW)  # mask_loss (84 * 84 there)
    out["mask"] = torch.mean(torch.square(quantile - RHO))
    pred_back = ref_decoder(m.back_decoder, ref_aux_head(m.back_head, m.back_encoder(td["pixels_attrib"].float())))[0]
    out["back"] = l1(pred_back.view(shape), td["background"].float())
    h, h_next = m.fore_encoder(obs), m.fore_encoder(td["next", "pixels"].float())  # InverseDynamics.forward
    out["action"] = F.mse_loss(m.inverse(torch.cat([h, h_next], dim=1)), td["action"])
    f, mk = ref_decoder(m.fore_decoder, ref_aux_head(m.fore_head, m.fore_encoder(td["pixels_aug"].float())))
    out["fore"] = l1((f * mk).view(shape), (fore * mask).detach())  # predictor.fore vs (fore * recon_mask).detach()
    return out, mask


@torch.no_grad()
def test_every_term_matches_the_reference_computed_independently():
    model = make_model()
    td = batch()
    out = SMGLoss(model, mask_ratio=RHO, **SCRIPT)(td.clone())
    ref, ref_mask = ref_losses(model, td)
    for name, coef in [("recon", 1.0), ("mask", 1.0), ("back", 2.0), ("action", 1.0), ("fore", 0.1)]:
        torch.testing.assert_close(out[f"loss_{name}"], coef * ref[name], msg=name)
    torch.testing.assert_close(out["mask_ratio"], ref_mask.mean())


@torch.no_grad()
def test_model_stacks_frames_as_the_reference_and_the_mask_is_soft():
    model = make_model()
    x = batch()["pixels"]
    fore, mask = model.foreground(x)
    ref_fore, ref_back, ref_mask, _ = ref_predictor(model, x.float())
    torch.testing.assert_close(fore, ref_fore)
    torch.testing.assert_close(model.background(x), ref_back)
    torch.testing.assert_close(mask.repeat_interleave(3, dim=1), ref_mask)  # one mask per frame, shared by RGB
    torch.testing.assert_close(model.mask(x), mask)
    assert mask.shape == (N, K, HW, HW) and 0 < mask.min() and mask.max() < 1  # a sigmoid, never thresholded
    assert 0 <= fore.min() and fore.max() <= 255


def test_foreground_encoder_is_the_given_one_and_background_starts_as_its_copy():
    model = make_model()
    x = batch()["pixels"]
    encoder = model.fore_encoder
    assert all(p is q for p, q in zip(model.fore_encoder.parameters(), encoder.parameters()))
    assert not any(p is q for p, q in zip(model.back_encoder.parameters(), encoder.parameters()))
    with torch.no_grad():
        torch.testing.assert_close(model.back_encoder(x), encoder(x))  # same initial weights
        torch.testing.assert_close(model.back_head.proj.weight, model.fore_head.proj.weight)
        next(model.back_encoder.parameters()).add_(1.0)  # but trained apart
    assert not torch.allclose(model.back_encoder(x), encoder(x))


@torch.no_grad()
def test_stored_mask_replaces_the_learned_one_in_recon_and_fore():
    model = make_model(learn_mask=False)
    assert not model.fore_decoder.with_mask and model.fore_decoder.conv3.out_channels == 3
    with pytest.raises(RuntimeError, match="learn_mask=False"):
        model.mask(batch()["pixels"])
    td = batch()
    out = SMGLoss(model, **{**SCRIPT, "mask_coef": 0.0})(td.clone())
    assert "loss_mask" not in out
    obs, m = td["pixels"].float(), td["mask"].float().repeat_interleave(3, dim=1)
    fore, _ = model.foreground(obs)
    recon = fore * m + model.background(obs) * (1 - m)
    torch.testing.assert_close(out["loss_recon"], (recon - obs).abs().mean())
    fore_aug, _ = model.foreground(td["pixels_aug"])
    torch.testing.assert_close(out["loss_fore"], 0.1 * (fore_aug * m - fore * m).abs().mean())
    torch.testing.assert_close(out["mask_ratio"], td["mask"].float().mean())
    with pytest.raises(ValueError, match="learn_mask=False"):
        SMGLoss(model, mask_coef=1.0)


def _grads(loss, term, td):
    m = loss.model
    for p in m.parameters():
        p.grad = None
    loss(td)[term].backward()
    out_grads = [p.grad for p in m.fore_decoder.conv3.parameters()]  # image channels 0-2, mask channel 3
    groups = {
        "encoder": [p.grad for p in m.fore_encoder.parameters()],
        "fore_head": [p.grad for p in m.fore_head.parameters()],
        "fore_image": [None if g is None else g[:3] for g in out_grads],
        "fore_mask": [None if g is None else g[3:] for g in out_grads],
        "back": [p.grad for p in (*m.back_encoder.parameters(), *m.back_head.parameters(),
                                  *m.back_decoder.parameters())],
        "inverse": [p.grad for p in m.inverse.parameters()],
    }
    reached = {name for name, gs in groups.items() if any(g is not None and g.abs().sum() > 0 for g in gs)}
    inputs = {k for k in ("pixels", "pixels_aug", "pixels_attrib")
              if td[k].grad is not None and td[k].grad.abs().sum() > 0}
    return reached, inputs


@pytest.mark.parametrize(
    "term, params, inputs",
    [
        # the reconstruction trains both branches (and the shared encoder), not the inverse dynamics
        ("loss_recon", {"encoder", "fore_head", "fore_image", "fore_mask", "back"}, {"pixels"}),
        # the mask ratio reaches only the mask path of the foreground branch
        ("loss_mask", {"encoder", "fore_head", "fore_mask"}, {"pixels"}),
        # the background model alone, from the attribution-augmented frames
        ("loss_back", {"back"}, {"pixels_attrib"}),
        ("loss_action", {"encoder", "inverse"}, {"pixels"}),
        # the clean foreground is the (detached) target: only the augmented view's pass gets gradient
        ("loss_fore", {"encoder", "fore_head", "fore_image", "fore_mask"}, {"pixels_aug"}),
    ],
)
def test_gradient_route_of_each_term(term, params, inputs):
    loss = SMGLoss(make_model(), **SCRIPT)
    reached, got_inputs = _grads(loss, term, batch(float_pixels=True))
    assert reached == params
    assert got_inputs == inputs


@torch.no_grad()
def test_reductions_and_keys():
    model = make_model()
    td = batch()
    mean = SMGLoss(model, **SCRIPT)(td.clone())
    none = SMGLoss(model, reduction="none", **SCRIPT)(td.clone())
    total = SMGLoss(model, reduction="sum", **SCRIPT)(td.clone())
    for key in ("loss_recon", "loss_mask", "loss_back", "loss_action", "loss_fore"):
        assert none[key].shape == (N,)
        torch.testing.assert_close(none[key].mean(), mean[key])
        torch.testing.assert_close(none[key].sum(), total[key])
    loss = SMGLoss(model, **{**SCRIPT, "back_coef": 0.0})
    assert "loss_back" not in loss(td.clone()) and "pixels_attrib" not in loss.in_keys
    nested = ("views", "aug")
    loss.set_keys(pixels_aug=nested)
    assert nested in loss.in_keys
    td2 = td.clone()
    td2[nested] = td2.pop("pixels_aug")
    torch.testing.assert_close(loss(td2)["loss_fore"], mean["loss_fore"])
    with pytest.raises(KeyError, match="views"):
        loss(td.clone())


def test_bad_arguments_raise_with_the_value():
    model = make_model()
    for kw, match in [({"back_coef": -1.0}, "-1"), ({"mask_ratio": 1.5}, "1.5"), ({"reduction": "max"}, "max")]:
        with pytest.raises(ValueError, match=match):
            SMGLoss(model, **kw)
    with pytest.raises(ValueError, match=r"\(1, 12, 28, 28\)"):
        model.foreground(torch.zeros(1, 12, HW, HW))
    with pytest.raises(TypeError, match="SMGModel"):
        SMGLoss(torch.nn.Linear(1, 1))


# --------------------------------------------------------------------------------- Q-consistency (the critic's)
@torch.no_grad()
def test_smg_q_consistency_is_q_orig_with_lambda_one():
    """smg.py: critic_loss += 0.5 * (mse(Q1(aug, a), Q1(s, a).detach()) + mse(Q2(aug, a), Q2(s, a).detach())),
    i.e. PAQCLoss(consistency="q_orig") with lmbda = 2 * consistency_scale = 1 (it averages over the heads)."""
    spec = Bounded(-1, 1, shape=(A,))
    torch.manual_seed(0)
    loss = PAQCLoss(make_actor(spec, 8, 16), make_qvalue(spec, 8, 16), consistency="q_orig", lmbda=1.0,
                    loss_function="l2")
    loss.make_value_estimator(gamma=0.99)
    g = torch.Generator().manual_seed(1)
    nxt = TensorDict(feature=torch.randn(N, 8, generator=g), reward=torch.randn(N, 1, generator=g),
                     done=torch.zeros(N, 1, dtype=torch.bool), terminated=torch.zeros(N, 1, dtype=torch.bool),
                     batch_size=[N])
    td = TensorDict(feature=torch.randn(N, 8, generator=g), feature_aug=torch.randn(N, 8, generator=g),
                    action=torch.rand(N, A, generator=g) * 2 - 1, next=nxt, batch_size=[N])
    out = loss(td.clone())
    q, q_aug = [], []
    for i in range(2):
        with loss.qvalue_network_params[i].to_module(loss.qvalue_network):
            q.append(loss.qvalue_network.module(td["feature"], td["action"]))
            q_aug.append(loss.qvalue_network.module(td["feature_aug"], td["action"]))
    expected = 0.5 * (F.mse_loss(q_aug[0], q[0]) + F.mse_loss(q_aug[1], q[1]))
    torch.testing.assert_close(out["loss_q_orig"], expected)


# ------------------------------------------------------------------------------------ attribution augmentation
def source(seed=0, n=5):
    g = torch.Generator().manual_seed(seed)
    return BackgroundSource(torch.randint(0, 256, (n, 3, HW, HW), dtype=torch.uint8, generator=g))


def ref_attribution(x, mask, imgs):
    """augmentations.attribution_augmentation: imgs in [0, 1] repeated over the frames, mask on 9 channels."""
    s_plus = x * mask
    s_tilde = ((s_plus / 255.0) + (imgs * (1 - mask))) * 255.0
    return s_tilde, imgs * 255


@pytest.mark.parametrize("soft", [True, False])
def test_attribution_augmentation_matches_the_reference(soft):
    g = torch.Generator().manual_seed(3)
    x = pixels(g)
    mask = torch.rand(N, K, HW, HW, generator=g)
    mask = mask if soft else (mask > 0.5).to(torch.uint8)
    src = source()
    out = AttributionAugmentation(src, seed=7)(TensorDict(pixels=x, mask=mask, batch_size=[N]))
    idx = src.sample_indices(N, K, torch.Generator().manual_seed(7))  # the same draw, from the same seed
    assert (idx == idx[:, :1]).all()  # one image per sample, for all of its frames (the reference's repeat)
    imgs = src.pool[idx[:, 0]].float().div(255).repeat(1, K, 1, 1)
    s_tilde, s_minus = ref_attribution(x.float(), mask.float().repeat_interleave(3, dim=1), imgs)
    assert out["pixels_attrib"].dtype == torch.uint8
    assert (out["pixels_attrib"].float() - s_tilde).abs().max() <= 0.5 + 1e-3  # rounded to uint8
    if not soft:
        assert torch.equal(out["pixels_attrib"].float(), s_tilde)
    torch.testing.assert_close(out["background"].float(), s_minus)
    assert torch.equal(out["pixels"], x)  # the clean frames are kept


def test_attribution_augmentation_rejects_bad_masks():
    aug = AttributionAugmentation(source(), seed=0)
    x = torch.zeros(N, 3 * K, HW, HW, dtype=torch.uint8)
    for mask, err, match in [
        (torch.zeros(N, 3 * K, HW, HW), ValueError, "shape"),
        (torch.full((N, K, HW, HW), 1.5), ValueError, "1.5"),
        (torch.zeros(N, K, HW, HW, dtype=torch.int32), TypeError, "int32"),
    ]:
        with pytest.raises(err, match=match):
            aug(TensorDict(pixels=x, mask=mask, batch_size=[N]))
    with pytest.raises(ValueError, match="background"):
        AttributionAugmentation(None)


def test_view_choice_draws_once_per_batch_with_the_given_probabilities():
    a, b = torch.zeros(N, 1), torch.ones(N, 1)
    choice = RandomViewChoice(["a", "b"], ["view"], probs=[0.25, 0.75], seed=0)
    picks = []
    for _ in range(2000):
        view = choice(TensorDict(a=a, b=b, batch_size=[N]))["view"]
        assert view is a or view is b  # the whole batch gets one view, not a copy
        picks.append(view is a)
    frac = sum(picks) / len(picks)
    assert abs(frac - 0.25) < 4 * (0.25 * 0.75 / len(picks)) ** 0.5  # SMG: randint(0, 3) == 0
    again = RandomViewChoice(["a", "b"], ["view"], probs=[0.25, 0.75], seed=0)
    assert [again.choose() == 0 for _ in range(50)] == picks[:50]  # seeded
    for probs in ([0.5], [0.6, 0.6], [-0.5, 1.5]):
        with pytest.raises(ValueError, match="probs"):
            RandomViewChoice(["a", "b"], ["view"], probs=probs)
