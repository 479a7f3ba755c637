"""SRM (spectrum random masking): the reference's masked spectrum computed independently, draws, keys, errors."""

import itertools

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from torchrl_pqda.transforms.srm import SpectrumRandomMask, mask_spectrum, spectrum_ring


def reference_srm(x: torch.Tensor, low: float, high: float) -> torch.Tensor:
    """DinoMini00/SMG's ``random_mask_freq_v2`` once it has drawn ``low`` and ``high`` (3-D FFT per frame)."""
    b, c, h, w = x.shape
    frames = torch.stack(torch.chunk(x, 3, dim=1), dim=1)  # [b, 3 frames, 3 rgb, h, w]
    f_w, f_h = torch.fft.fftfreq(w).abs(), torch.fft.fftfreq(h).abs()
    kernel = torch.outer(f_h < high, f_w < high) & ~torch.outer(f_h < low, f_w < low)
    out = torch.fft.ifftn(torch.fft.fftn(frames, dim=(2, 3, 4)) * ~kernel, dim=(2, 3, 4)).real
    return torch.cat(torch.chunk(out, 3, dim=1), dim=2).squeeze(1).reshape(b, c, h, w)


def frames(n=4, c=9, size=16, seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.randint(0, 256, (n, c, size, size), dtype=torch.uint8, generator=g)


def test_matches_the_reference_on_the_drawn_ring():
    x = frames(n=3, size=84)
    t = SpectrumRandomMask(p=1.0, seed=5)
    apply, low, high = t.draw(3)
    t.set_seed(5)
    out = t(TensorDict(pixels=x.clone(), batch_size=[3]))["pixels"]
    assert bool(apply.all()) and bool((low == low[0]).all())  # one draw for the whole batch
    expected = reference_srm(x.float(), float(low[0]), float(high[0])).round().clamp(0, 255)
    diff = (out.float() - expected).abs()
    assert diff.max() <= 1 and (diff > 0).float().mean() < 1e-3  # equal up to a rounding tie here and there
    assert not torch.equal(out, x) or float(high[0]) == float(low[0])


def test_the_ring_is_exactly_the_band_of_frequency_indices():
    h, w = 10, 7
    low, high = torch.tensor([0.1, 0.0, 0.3]), torch.tensor([0.31, 0.05, 0.3])
    ring = spectrum_ring(h, w, low, high)
    for s, (i, j) in itertools.product(range(3), itertools.product(range(h), range(w))):
        f = max(abs(i if i <= (h - 1) // 2 else i - h) / h, abs(j if j <= (w - 1) // 2 else j - w) / w)
        f = float(torch.tensor(f, dtype=torch.float32))  # the edges are float32, like the reference's fftfreq
        assert bool(ring[s, i, j]) == (float(low[s]) <= f < float(high[s])), (s, i, j, f)
    assert not ring[2].any()  # an empty ring (high == low) masks nothing


def test_masked_frequencies_are_zero_and_the_others_untouched():
    x = frames(n=2, c=3).float()
    ring = spectrum_ring(16, 16, torch.tensor([0.1, 0.2]), torch.tensor([0.25, 0.3]))
    y = mask_spectrum(x, ring)
    fx, fy = torch.fft.fft2(x), torch.fft.fft2(y)
    on = ring[:, None].expand_as(fx)
    assert fy[on].abs().max() < 1e-2
    torch.testing.assert_close(fy[~on], fx[~on], atol=1e-2, rtol=1e-4)


def test_the_image_stays_real_and_in_range():
    ring = spectrum_ring(16, 16, torch.tensor([0.0]), torch.tensor([0.2]))  # removes the mean and low frequencies
    x = frames(n=1, c=3).float()
    full = torch.fft.ifft2(torch.fft.fft2(x) * ~ring[:, None])
    assert full.imag.abs().max() < 1e-3 * full.real.abs().max()  # the ring is symmetric under f -> -f
    assert full.real.min() < 0  # so the float result leaves [0, 255] ...
    t = SpectrumRandomMask(p=1.0, low_range=(0.0, 0.0), width_range=(0.2, 0.2), seed=0)
    out = t(TensorDict(pixels=x.to(torch.uint8), batch_size=[1]))["pixels"]
    assert out.dtype == torch.uint8  # ... and the transform clamps it back
    torch.testing.assert_close(out.float(), full.real.round().clamp(0, 255), atol=1, rtol=0)


def test_draws_follow_the_reference_ranges_and_probability():
    t = SpectrumRandomMask(seed=0)
    applied, lows, widths = [], [], []
    for _ in range(400):
        apply, low, high = t.draw(8)
        assert bool((apply == apply[0]).all()) and bool((low == low[0]).all())  # per batch
        applied.append(bool(apply[0]))
        lows.append(float(low[0]))
        widths.append(float(high[0] - low[0]))
    assert 0.4 < sum(applied) / len(applied) < 0.6
    assert min(lows) >= 0 and max(lows) <= 0.5 and max(lows) > 0.45
    assert min(widths) >= 0 and max(widths) <= 0.05 + 1e-9
    assert all(abs(v * 100 - round(v * 100)) < 1e-6 for v in lows)  # 2 decimals


def test_per_batch_masks_all_or_nothing_per_sample_mixes():
    x = frames(n=16)
    for seed in range(6):
        out = SpectrumRandomMask(seed=seed)(TensorDict(pixels=x.clone(), batch_size=[16]))["pixels"]
        changed = (out != x).flatten(1).any(1)
        assert bool(changed.all()) or not bool(changed.any())
    t = SpectrumRandomMask(per_sample=True, width_range=(0.05, 0.05), seed=0)
    changed = (t(TensorDict(pixels=x.clone(), batch_size=[16]))["pixels"] != x).flatten(1).any(1)
    assert 0 < int(changed.sum()) < 16


def test_keys_leading_dims_and_the_next_frames():
    x = frames(n=6).view(2, 3, 9, 16, 16)
    td = TensorDict(pixels=x.clone(), next=TensorDict(pixels=x.clone(), batch_size=[2, 3]), batch_size=[2, 3])
    out = SpectrumRandomMask(out_keys=["pixels_srm"], p=1.0, width_range=(0.05, 0.05), seed=0)(td)
    assert torch.equal(out["pixels"], x) and torch.equal(out["next", "pixels"], x)  # clean and next frames kept
    assert out["pixels_srm"].shape == x.shape and not torch.equal(out["pixels_srm"], x)


def test_in_a_replay_buffer_and_determinism():
    def sample(seed):
        torch.manual_seed(0)
        rb = TensorDictReplayBuffer(storage=LazyTensorStorage(8), batch_size=4,
                                    transform=SpectrumRandomMask(p=1.0, seed=seed))
        rb.extend(TensorDict(pixels=frames(n=8), batch_size=[8]))
        return rb.sample()["pixels"]
    assert torch.equal(sample(1), sample(1))
    assert sample(1).dtype == torch.uint8


def test_bad_arguments_and_inputs_raise_with_the_value():
    for kw, match in [({"p": 1.5}, "1.5"), ({"low_range": (0.2, 0.6)}, "0.6"), ({"width_range": (-1, 0)}, "-1"),
                      ({"decimals": -2}, "-2"), ({"in_keys": ["a", "b"], "out_keys": ["c"]}, "one to one")]:
        with pytest.raises(ValueError, match=match):
            SpectrumRandomMask(**kw)
    with pytest.raises(TypeError, match="uint8"):
        SpectrumRandomMask()(TensorDict(pixels=torch.rand(2, 9, 8, 8), batch_size=[2]))
    with pytest.raises(KeyError, match="pixels"):
        SpectrumRandomMask()(TensorDict(obs=frames(n=2), batch_size=[2]))
