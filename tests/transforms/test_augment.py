"""Behaviour tests of the sampling-time augmentations (RandomShift, FBDA, baselines)."""

from __future__ import annotations

import colorsys

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyMemmapStorage, TensorDictReplayBuffer
from torchrl.envs import Compose

from torchrl_pqda.data.background_source import BackgroundSource
from torchrl_pqda.transforms.color_jitter import JitterParams, color_jitter_hsv, color_jitter_matrix
from torchrl_pqda.transforms.fbda import FBDATransform
from torchrl_pqda.transforms.fbda_ablations import BackgroundReplace, ForegroundJitter
from torchrl_pqda.transforms.random_conv import RandomConv
from torchrl_pqda.transforms.random_overlay import RandomOverlay
from torchrl_pqda.transforms.random_shift import RandomShift

B, K, H, W = 6, 3, 16, 16


def _batch(seed: int = 0, b: int = B) -> TensorDict:
    g = torch.Generator().manual_seed(seed)
    pixels = torch.randint(0, 256, (b, 3 * K, H, W), dtype=torch.uint8, generator=g)
    mask = torch.zeros(b, K, H, W, dtype=torch.uint8)
    mask[:, :, 4:12, 4:12] = 1
    return TensorDict(pixels=pixels, mask=mask, batch_size=[b])


def _const_source(n: int = 5) -> BackgroundSource:
    """Each pool entry a constant colour: entry i has value 10 * (i + 1) + channel."""
    pool = torch.stack([torch.full((3, H, W), 10 * (i + 1), dtype=torch.uint8) for i in range(n)])
    pool += torch.arange(3, dtype=torch.uint8).view(1, 3, 1, 1)
    return BackgroundSource(pool)


def _video_source(frames: int = 40) -> BackgroundSource:
    """A video whose frame t has constant value t (all channels)."""
    pool = torch.arange(frames, dtype=torch.uint8).view(frames, 1, 1, 1).expand(frames, 3, H, W).contiguous()
    return BackgroundSource(pool, clip_lengths=[frames])


# ------------------------------------------------------------------------------------------------ RandomShift
def test_random_shift_keeps_pixels_and_mask_aligned():
    td = _batch()
    pixels = torch.zeros(B, 3 * K, H, W, dtype=torch.uint8)
    pixels[:, :, 6:9, 7:10] = 200  # a known square, same place in every frame
    mask = (pixels[:, ::3] > 0).to(torch.uint8)
    td = TensorDict(pixels=pixels, mask=mask, batch_size=[B])
    out = RandomShift(in_keys=["pixels", "mask"], pad=4, seed=1)(td)
    assert out["pixels"].dtype == torch.uint8 and out["mask"].dtype == torch.uint8
    assert torch.equal((out["pixels"][:, ::3] > 0).to(torch.uint8), out["mask"])
    # the square moved as a whole (pad 4 < distance to the border), and not identically for every sample
    assert (out["mask"].sum((1, 2, 3)) == 9 * K).all()
    pos = out["mask"][:, 0].flatten(1).argmax(1)
    assert len(set(pos.tolist())) > 1
    # stacked frames shift together
    assert torch.equal(out["pixels"][:, 0:3], out["pixels"][:, 3:6])


def test_random_shift_is_a_replicate_pad_crop():
    x = torch.arange(36, dtype=torch.uint8).view(1, 1, 6, 6)
    td = TensorDict(pixels=x.clone(), batch_size=[1])
    t = RandomShift(pad=2, seed=0)
    offsets = t._draw(lambda g: torch.randint(0, 5, (1, 2), generator=g))
    t.set_seed(0)
    out = t(td)["pixels"][0, 0]
    padded = torch.nn.functional.pad(x.float(), [2, 2, 2, 2], mode="replicate")[0, 0]
    dy, dx = offsets[0].tolist()
    assert torch.equal(out, padded[dy : dy + 6, dx : dx + 6].to(torch.uint8))


def test_random_shift_nested_keys_and_batch_shape_mismatch():
    td = _batch()
    td["next"] = TensorDict(pixels=td["pixels"].clone(), batch_size=[B])
    out = RandomShift(in_keys=[("next", "pixels")], seed=0)(td)
    assert out["next", "pixels"].shape == (B, 9, H, W)
    td["small"] = torch.zeros(B, 3, 8, 8, dtype=torch.uint8)
    with pytest.raises(ValueError, match="small"):
        RandomShift(in_keys=["pixels", "small"])(td)
    with pytest.raises(ValueError, match="-1"):
        RandomShift(pad=-1)


# ----------------------------------------------------------------------------------------------------- FBDA
def test_fbda_foreground_is_jittered_and_background_from_source():
    td = _batch()
    src = _const_source()
    fbda = FBDATransform(background=src, hue=0.2, seed=3)
    out = fbda(td.clone())
    aug = out["pixels_aug"].view(B, K, 3, H, W)
    fg = td["mask"].view(B, K, 1, H, W).expand(B, K, 3, H, W).bool()
    # replay the same draw to get the parameters, and check the foreground equals Color(pixels) there
    fbda.set_seed(3)
    params, idx = fbda._draw(lambda g: (fbda._draw_params(B, g), src.sample_indices(B, K, g)))
    expected = color_jitter_matrix(td["pixels"].view(B, K, 3, H, W), params, out_dtype=torch.uint8)
    assert torch.equal(aug[fg], expected[fg])
    # background pixels come from the source: constant pool entries, one per sample, the same for all k frames
    bg_vals = aug.masked_select(~fg).view(-1)
    assert set(bg_vals.tolist()) <= set(src.pool.unique().tolist())
    bg_r = aug[:, :, 0, 0, 0]  # a background pixel, red channel, per sample and frame
    assert (bg_r == bg_r[:, :1]).all()
    assert torch.equal(aug[:, :, :, 0, 0], src.pool[idx[:, 0], :, 0, 0][:, None].expand(B, K, 3))
    # clean pixels untouched
    assert torch.equal(out["pixels"], td["pixels"])


def test_fbda_identity_with_zero_jitter_and_full_mask():
    td = _batch()
    td["mask"] = torch.ones(B, K, H, W, dtype=torch.uint8)
    for jitter in ("matrix", "hsv"):
        fbda = FBDATransform(background=_const_source(), brightness=0, contrast=0, saturation=0, hue=0, jitter=jitter)
        assert torch.equal(fbda(td.clone())["pixels_aug"], td["pixels"])
    # identity parameters through the matrix path itself (not the skip) are exact too
    ones = torch.ones(B)
    p = JitterParams(ones, ones, ones, torch.zeros(B))
    x = td["pixels"].view(B, K, 3, H, W)
    assert torch.equal(color_jitter_matrix(x, p, out_dtype=torch.uint8), x)


def test_fbda_seed_determinism_and_per_sample_params():
    td = _batch()
    a = FBDATransform(background=_const_source(), seed=7)(td.clone())["pixels_aug"]
    b = FBDATransform(background=_const_source(), seed=7)(td.clone())["pixels_aug"]
    c = FBDATransform(background=_const_source(), seed=8)(td.clone())["pixels_aug"]
    assert torch.equal(a, b) and not torch.equal(a, c)
    # identical inputs in every sample: different samples still get different outputs (own params)
    same = _batch(b=1).expand(B).clone()
    out = FBDATransform(background=_const_source(), seed=0)(same)["pixels_aug"]
    assert len({tuple(o.flatten()[::97].tolist()) for o in out}) == B


def test_fbda_stacked_frames_share_params():
    # identical stacked frames -> identical augmented frames (same jitter, same still background)
    td = _batch()
    frame = td["pixels"][:, :3]
    td["pixels"] = frame.repeat(1, K, 1, 1)
    out = FBDATransform(background=_const_source(), seed=0)(td)["pixels_aug"]
    assert torch.equal(out[:, 0:3], out[:, 3:6]) and torch.equal(out[:, 0:3], out[:, 6:9])


def test_fbda_video_background_advances_one_frame_per_stacked_frame():
    td = _batch()
    td["mask"].zero_()
    out = FBDATransform(background=_video_source(), seed=0)(td)["pixels_aug"].view(B, K, 3, H, W)
    t = out[:, :, 0, 0, 0].long()  # frame index per sample and stacked frame
    assert (t[:, 1:] - t[:, :-1] == 1).all()
    assert len(set(t[:, 0].tolist())) > 1


def test_hue_direction_matches_hsv():
    red = torch.tensor([200, 30, 30], dtype=torch.uint8).view(1, 1, 3, 1, 1).expand(1, 1, 3, 2, 2)
    one = torch.ones(1)
    p = JitterParams(one, one, one, torch.tensor([0.05]))
    for fn in (color_jitter_matrix, color_jitter_hsv):
        r, g, b = (fn(red, p)[0, 0, :, 0, 0] / 255).tolist()
        h = colorsys.rgb_to_hsv(r, g, b)[0]
        assert 0.02 < h < 0.08, (fn.__name__, h)


def test_fbda_nested_keys_and_leading_dims():
    td = _batch()
    nested = TensorDict(next=TensorDict(pixels=td["pixels"], mask=td["mask"], batch_size=[B]), batch_size=[B])
    t = FBDATransform([("next", "pixels"), ("next", "mask")], [("next", "pixels_aug")], background=_const_source(),
                      seed=0)
    assert t(nested)["next", "pixels_aug"].shape == (B, 9, H, W)
    td2 = TensorDict(pixels=td["pixels"].view(2, 3, 9, H, W), mask=td["mask"].view(2, 3, K, H, W), batch_size=[2, 3])
    assert FBDATransform(background=_const_source(), seed=0)(td2)["pixels_aug"].shape == (2, 3, 9, H, W)


def test_bad_inputs_raise_with_the_value():
    td = _batch()
    fbda = FBDATransform(background=_const_source())
    with pytest.raises(TypeError, match="float32"):
        fbda(td.clone().set("pixels", td["pixels"].float()))
    with pytest.raises(ValueError, match=r"\(6, 2, 16, 16\)"):
        fbda(td.clone().set("mask", td["mask"][:, :2]))
    with pytest.raises(ValueError, match="multiple of 3"):
        fbda(td.clone().set("pixels", td["pixels"][:, :8]))
    with pytest.raises(KeyError, match="mask"):
        fbda(TensorDict(pixels=td["pixels"], batch_size=[B]))
    with pytest.raises(ValueError, match="cubic"):
        FBDATransform(jitter="cubic")
    with pytest.raises(ValueError, match="hue"):
        FBDATransform(hue=0.7)
    with pytest.raises(ValueError, match="brightness"):
        FBDATransform(brightness=-1)
    with pytest.raises(ValueError, match="alpha"):
        RandomOverlay(alpha=2.0)
    with pytest.raises(ValueError, match="2 key.*frames, mask.*'pixels'"):
        FBDATransform(in_keys=["pixels"])
    with pytest.raises(ValueError, match="must differ"):
        RandomConv(in_keys=["pixels"], out_keys="pixels")


# ------------------------------------------------------------------------------------------------ baselines
def test_baselines_write_out_key_and_keep_clean_pixels():
    td = _batch()
    src = _const_source()
    fg = td["mask"].repeat_interleave(3, dim=1).bool()
    out = BackgroundReplace(background=src, seed=0)(td.clone())
    assert torch.equal(out["pixels_aug"][fg], td["pixels"][fg])  # foreground kept
    assert set(out["pixels_aug"][~fg].unique().tolist()) <= set(src.pool.unique().tolist())
    out = ForegroundJitter(seed=0)(td.clone())
    assert torch.equal(out["pixels_aug"][~fg], td["pixels"][~fg])  # background kept
    assert not torch.equal(out["pixels_aug"][fg], td["pixels"][fg])
    out = RandomOverlay(background=src, alpha=0.5, seed=0)(td.clone())
    img = out["pixels_aug"].float() * 2 - td["pixels"].float()  # = image, up to rounding
    assert (img[:, :3] - img[:, 3:6]).abs().max() <= 2  # one image across stacked frames
    out = RandomConv(seed=0)(td.clone())
    assert out["pixels_aug"].dtype == torch.uint8 and not torch.equal(out["pixels_aug"], td["pixels"])
    for o in (out,):
        assert torch.equal(o["pixels"], td["pixels"])


def test_random_conv_matches_per_sample_reference():
    td = _batch(b=2)
    t = RandomConv(seed=5)
    out = t(td.clone())["pixels_aug"]
    t.set_seed(5)
    w = t._draw(lambda g: torch.randn(2 * 3, 3, 3, 3, generator=g))
    for i in range(2):  # DMC-GB's per-sample loop, as the reference
        x = td["pixels"][i].view(K, 3, H, W).float() / 255
        x = torch.nn.functional.pad(x, [1] * 4, mode="replicate")
        ref = torch.sigmoid(torch.nn.functional.conv2d(x, w[3 * i : 3 * i + 3])) * 255
        assert (ref.round().to(torch.uint8).view(9, H, W).int() - out[i].int()).abs().max() <= 1


# ------------------------------------------------------------------------------------------- buffer and env
def test_in_replay_buffer_with_memmap_and_prefetch(tmp_path):
    td = _batch(b=32)
    td["next"] = TensorDict(pixels=td["pixels"].clone(), mask=td["mask"].clone(), batch_size=[32])
    rb = TensorDictReplayBuffer(
        storage=LazyMemmapStorage(64, scratch_dir=tmp_path),
        batch_size=8,
        prefetch=2,
        transform=Compose(
            RandomShift(in_keys=["pixels", "mask"], seed=0),
            RandomShift(in_keys=[("next", "pixels")], seed=1),
            FBDATransform(background=_const_source(), seed=2),
        ),
    )
    rb.extend(td)
    for _ in range(4):
        s = rb.sample()
        assert s["pixels_aug"].dtype == torch.uint8 and s["pixels_aug"].shape == (8, 9, H, W)
        assert s["mask"].dtype == torch.uint8
    stored = rb.storage[:32]  # rb[:] would run the transforms
    assert torch.equal(stored["pixels"], td["pixels"])  # the buffer keeps the clean frames


@pytest.mark.parametrize(
    "make",
    [lambda: RandomShift(), lambda: FBDATransform(background=_const_source()), lambda: RandomConv()],
)
def test_env_side_use_raises(make):
    from torchrl.envs import TransformedEnv
    from torchrl.testing.mocking_classes import ContinuousActionVecMockEnv

    with pytest.raises(RuntimeError, match="sampling-time"):
        TransformedEnv(ContinuousActionVecMockEnv(), make())
    t = make()
    with pytest.raises(RuntimeError, match="sampling-time"):
        t._call(_batch())
    env = TransformedEnv(ContinuousActionVecMockEnv(), Compose(make()))
    with pytest.raises(RuntimeError, match="sampling-time"):
        env.reset()


def test_never_keyed_on_training_and_pickles():
    import pickle

    td = _batch()
    t = FBDATransform(background=_const_source(), seed=4)
    a = t.eval()(td.clone())["pixels_aug"]
    t2 = pickle.loads(pickle.dumps(FBDATransform(background=_const_source(), seed=4)))
    b = t2.train()(td.clone())["pixels_aug"]
    assert torch.equal(a, b)


def _masks_per_frame(b: int = B) -> torch.Tensor:
    """A different foreground square in each stacked frame (as a moving agent has)."""
    mask = torch.zeros(b, K, H, W, dtype=torch.uint8)
    for j in range(K):
        mask[:, j, 2 + 3 * j: 8 + 3 * j, 1 + 4 * j: 7 + 4 * j] = 1
    return mask


@pytest.mark.parametrize("motion", ["static", "per_frame", "pan"])
def test_each_stacked_frame_is_replaced_under_its_own_mask(motion):
    """Frame j keeps its pixels exactly where mask j is set and takes the background elsewhere. Fails when FBDA
    applies one frame's mask to the whole stack (made as a bug in a copy: newest frame's mask for all k frames,
    this test failed for every motion)."""
    td = _batch()
    td["mask"] = _masks_per_frame()
    out = BackgroundReplace(background=_const_source(), motion=motion, seed=0)(td.clone())["pixels_aug"]
    frames, aug = td["pixels"].view(B, K, 3, H, W), out.view(B, K, 3, H, W)
    for j in range(K):
        fg = td["mask"][:, j].bool()[:, None].expand(B, 3, H, W)
        assert torch.equal(aug[:, j][fg], frames[:, j][fg])
        assert (aug[:, j][~fg] % 10 == torch.arange(3).view(1, 3, 1, 1).expand(B, 3, H, W)[~fg]).all()


def test_per_frame_motion_gives_each_stacked_frame_its_own_background():
    td = _batch(b=32)
    td["mask"] = torch.zeros(32, K, H, W, dtype=torch.uint8)
    still = FBDATransform(background=_const_source(), jitter="none", motion="static", seed=0)(td.clone())
    moving = FBDATransform(background=_const_source(), jitter="none", motion="per_frame", seed=0)(td.clone())
    level = lambda t: t["pixels_aug"].view(32, K, 3, H, W)[:, :, 0, 0, 0]
    assert (level(still) == level(still)[:, :1]).all()
    assert (level(moving) != level(moving)[:, :1]).any(1).float().mean() > 0.5
    over = RandomOverlay(background=_const_source(), alpha=1.0, motion="per_frame", seed=0)(td.clone())
    assert (level(over) != level(over)[:, :1]).any(1).float().mean() > 0.5


def _hsv_reference(frame: torch.Tensor, b: float, c: float, s: float, h: float) -> torch.Tensor:
    """torchvision's ColorJitter maps in its documented definitions, one frame ``[3, H, W]`` in [0, 1]:
    brightness ``x * b``; contrast, a blend with the mean of the greyscale image; saturation, a blend with the
    greyscale image (ITU-R 601 luma); hue, a shift of HSV's hue by ``h`` turns (``colorsys``, pixel by pixel)."""
    grey = lambda x: 0.299 * x[0] + 0.587 * x[1] + 0.114 * x[2]
    x = (frame * b).clamp(0, 1)
    x = (c * x + (1 - c) * grey(x).mean()).clamp(0, 1)
    x = (s * x + (1 - s) * grey(x)).clamp(0, 1)
    out = torch.empty_like(x)
    for i in range(x.shape[1]):
        for j in range(x.shape[2]):
            hh, ss, vv = colorsys.rgb_to_hsv(*x[:, i, j].tolist())
            out[:, i, j] = torch.tensor(colorsys.hsv_to_rgb((hh + h) % 1.0, ss, vv))
    return out


@pytest.mark.parametrize("b, c, s, h", [(1.3, 1, 1, 0), (1, 0.6, 1, 0), (1, 1, 0.5, 0), (1, 1, 1, 0.25),
                                        (0.8, 1.2, 1.4, -0.4)])
def test_hsv_jitter_is_torchvisions_colour_jitter(b, c, s, h):
    """Fails when a step departs from torchvision's definition (made as a bug in a copy: contrast blending with
    the mean of all channels instead of the greyscale mean; the contrast cases failed)."""
    g = torch.Generator().manual_seed(3)
    frames = torch.randint(0, 256, (1, 2, 3, 6, 6), dtype=torch.uint8, generator=g)
    params = JitterParams(*(torch.tensor([float(v)]) for v in (b, c, s, h)))
    out = color_jitter_hsv(frames, params) / 255
    for k in range(2):
        torch.testing.assert_close(out[0, k], _hsv_reference(frames[0, k].float() / 255, b, c, s, h), atol=2e-3, rtol=0)


def test_matrix_jitter_is_exact_for_brightness_contrast_and_saturation():
    """Without clamping (mid-range pixels, mild factors) the fast matrix form gives torchvision's brightness,
    contrast and saturation exactly; only its hue is an approximation."""
    g = torch.Generator().manual_seed(4)
    frames = torch.randint(90, 160, (1, 1, 3, 6, 6), dtype=torch.uint8, generator=g)
    for b, c, s in [(1.2, 1, 1), (1, 0.7, 1), (1, 1, 0.6), (1.1, 0.8, 1.3)]:
        params = JitterParams(*(torch.tensor([float(v)]) for v in (b, c, s, 0.0)))
        out = color_jitter_matrix(frames, params) / 255
        ref = _hsv_reference(frames[0, 0].float() / 255, b, c, s, 0.0)
        torch.testing.assert_close(out[0, 0], ref, atol=2e-3, rtol=0)
