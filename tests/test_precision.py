"""Precision: resolving fp32/bf16/auto per device (hardware mocked), and the encoder computing in bf16."""

import pytest
import torch

from torchrl_pqda import precision
from torchrl_pqda.modules import PixelEncoder
from torchrl_pqda.precision import autocast, cpu_has_bf16, resolve_precision


@pytest.fixture
def cpu_bf16(monkeypatch):
    """Set whether the CPU reports bf16 matrix units."""
    def set_flags(has: bool) -> None:
        monkeypatch.setattr(precision.platform, "machine", lambda: "x86_64")
        monkeypatch.setattr(precision, "_cpuinfo_flags", lambda: {"avx2", "amx_bf16"} if has else {"avx2"})
    return set_flags


def test_auto_is_bf16_with_bf16_units_and_fp32_without(cpu_bf16):
    cpu_bf16(True)
    assert resolve_precision("auto", "cpu") is torch.bfloat16
    cpu_bf16(False)
    assert resolve_precision("auto", "cpu") is torch.float32
    assert resolve_precision("fp32", "cpu") is torch.float32


def test_explicit_bf16_without_units_is_kept_with_a_warning(cpu_bf16):
    cpu_bf16(False)
    with pytest.warns(UserWarning, match="emulated"):
        assert resolve_precision("bf16", "cpu") is torch.bfloat16


def test_unknown_precision_names_the_value():
    with pytest.raises(ValueError, match="'fp16'"):
        resolve_precision("fp16")


def test_cpuinfo_flags_read_the_flags_line(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nflags\t\t: fpu avx512f avx512_bf16\nbogomips\t: 4200\n")
    assert precision._cpuinfo_flags(info) == {"fpu", "avx512f", "avx512_bf16"}
    assert precision._cpuinfo_flags(tmp_path / "absent") is None


def test_without_cpuinfo_the_torch_probe_decides_and_arm_is_fp32(monkeypatch):
    monkeypatch.setattr(precision, "_cpuinfo_flags", lambda: None)
    monkeypatch.setattr(precision.platform, "machine", lambda: "AMD64")
    monkeypatch.setattr(torch.cpu, "_is_amx_tile_supported", lambda: False, raising=False)
    monkeypatch.setattr(torch.cpu, "_is_avx512_bf16_supported", lambda: True, raising=False)
    assert cpu_has_bf16()
    monkeypatch.setattr(torch.cpu, "_is_avx512_bf16_supported", lambda: False, raising=False)
    assert not cpu_has_bf16()
    monkeypatch.setattr(precision.platform, "machine", lambda: "arm64")
    monkeypatch.setattr(precision, "_cpuinfo_flags", lambda: {"bf16"})
    assert not cpu_has_bf16()


@pytest.mark.parametrize("supported", [True, False])
def test_auto_on_cuda_follows_the_gpu(monkeypatch, supported):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "is_bf16_supported", lambda including_emulation=True: supported)
    assert resolve_precision("auto", "cuda") is (torch.bfloat16 if supported else torch.float32)


def test_autocast_fp32_is_a_no_op_and_bf16_keeps_fp32_weights():
    conv = torch.nn.Conv2d(3, 4, 3)
    x = torch.rand(1, 3, 8, 8)
    with autocast(torch.float32):
        assert conv(x).dtype == torch.float32
    with autocast(torch.bfloat16):
        assert conv(x).dtype == torch.bfloat16
    assert conv.weight.dtype == torch.float32
    with pytest.raises(ValueError, match="int8"), autocast(torch.int8):
        pass


def test_bf16_encoder_matches_fp32_and_trains_fp32_weights():
    torch.manual_seed(0)
    ref = PixelEncoder(9, 84)
    pixels = torch.randint(0, 256, (4, 9, 84, 84), dtype=torch.uint8)
    fast = PixelEncoder(9, 84, precision="bf16", channels_last=True)
    fast.load_state_dict(ref.state_dict())
    assert fast.convs[0].weight.is_contiguous(memory_format=torch.channels_last)
    out_ref, out = ref(pixels), fast(pixels)
    assert out.dtype == torch.float32
    # LayerNorm + tanh features in [-1, 1]: bf16's 8 significant bits move them by a few hundredths at most
    torch.testing.assert_close(out, out_ref, atol=0.05, rtol=0)
    assert not torch.equal(out, out_ref)  # bf16 did run
    out.sum().backward()
    assert all(p.dtype == torch.float32 and p.grad.dtype == torch.float32 for p in fast.parameters())
    assert all(torch.isfinite(p.grad).all() for p in fast.parameters())


def test_channels_last_fp32_is_the_same_function():
    torch.manual_seed(0)
    ref = PixelEncoder(9, 84)
    cl = PixelEncoder(9, 84, channels_last=True)
    cl.load_state_dict(ref.state_dict())
    pixels = torch.randint(0, 256, (3, 2, 9, 84, 84), dtype=torch.uint8)  # leading batch dims kept
    torch.testing.assert_close(cl(pixels), ref(pixels), atol=1e-5, rtol=1e-5)
    cl.set_precision(channels_last=False)
    assert cl.convs[0].weight.is_contiguous()


def test_encoder_resolves_auto_on_its_device_and_refuses_unknown_names(cpu_bf16):
    enc = PixelEncoder(9, 84, precision="auto")
    cpu_bf16(False)
    assert enc.compute_dtype(torch.device("cpu")) is torch.float32
    enc.set_precision("auto")  # a new setting drops what was resolved
    cpu_bf16(True)
    assert enc.compute_dtype(torch.device("cpu")) is torch.bfloat16
    with pytest.raises(ValueError, match="'fp16'"):
        enc.set_precision("fp16")


def _bf16_outputs(encoder: PixelEncoder) -> list[torch.dtype]:
    """Records the dtype of the encoder's first conv output at every call."""
    seen: list[torch.dtype] = []
    encoder.convs[0].register_forward_hook(lambda _m, _i, out: seen.append(out.dtype))
    return seen


def _batch(n=8, seed=0):
    from tensordict import TensorDict

    g = torch.Generator().manual_seed(seed)
    pix = lambda: torch.randint(0, 256, (n, 9, 84, 84), dtype=torch.uint8, generator=g)
    return TensorDict(
        pixels=pix(), pixels_aug=pix(), action=torch.rand(n, 1, generator=g) * 2 - 1,
        next=TensorDict(pixels=pix(), reward=torch.rand(n, 1, generator=g),
                        done=torch.zeros(n, 1, dtype=torch.bool), terminated=torch.zeros(n, 1, dtype=torch.bool),
                        batch_size=[n]),
        batch_size=[n])


def _agent(precision: str):
    from torchrl.data import Bounded

    from torchrl_pqda.agents import PixelSAC, SACConfig

    torch.manual_seed(0)
    config = SACConfig(hidden_dim=32, encoder_layers=2, consistency="paqc", precision=precision, channels_last=True,
                       views={"pixels": "feature", "pixels_aug": "feature_aug"})
    return PixelSAC(Bounded(-1, 1, shape=(1,)), 9, 84, config)


def test_bf16_update_keeps_fp32_master_weights_and_optimiser_states_and_tracks_fp32():
    ref, agent = _agent("fp32"), _agent("bf16")
    seen = _bf16_outputs(agent.encoder.module)
    torch.manual_seed(1)
    expected = ref.update(_batch(seed=0))
    torch.manual_seed(1)  # the same actor samples
    got = agent.update(_batch(seed=0))
    # on the same weights, bf16 convs move the update's terms by well under a percent
    # (results/bench/precision_numerics.md); after an Adam step the weights differ, so only the first is compared
    for key in ("loss_qvalue", "loss_actor", "loss_alpha", "entropy", "q_mean"):
        assert got[key] == pytest.approx(expected[key], rel=1e-2, abs=1e-3), key
    got = agent.update(_batch(seed=1))  # the second update also steps the actor and alpha
    assert set(got) == set(expected) and all(torch.isfinite(torch.tensor(v)) for v in got.values())
    assert seen and set(seen) == {torch.bfloat16}  # the online encoder ran in bf16 on both views
    assert all(p.dtype == torch.float32 for p in agent.parameters())
    for optim in agent.optimizers.values():
        states = [t for s in optim.state.values() for t in s.values() if torch.is_tensor(t) and t.is_floating_point()]
        assert states and all(t.dtype == torch.float32 for t in states)


def test_eval_under_bf16_and_checkpoint_precision_override(tmp_path):
    from torchrl_pqda.evaluation import evaluate, mode_env_factory
    from torchrl_pqda.runner.checkpoint import load_policy, save_agent_checkpoint

    env_cfg = {"task": "cartpole-swingup", "frame_stack": 3, "action_repeat": 8, "image_size": 84,
               "render_quality": "fast"}
    save_agent_checkpoint(tmp_path / "a.pt", _agent("fp32"), {"env": env_cfg, "seed": 0})
    policy, _ = load_policy(tmp_path / "a.pt")
    assert {m.precision for m in policy.modules() if isinstance(m, PixelEncoder)} == {"fp32"}
    policy, _ = load_policy(tmp_path / "a.pt", precision="bf16")
    (encoder,) = [m for m in policy.modules() if isinstance(m, PixelEncoder)]
    seen = _bf16_outputs(encoder)
    records = evaluate(policy, mode_env_factory(env_cfg), ["train"], episodes=1, seed=42, max_steps=3)
    assert seen and set(seen) == {torch.bfloat16}
    assert len(records) == 1 and records[0]["length"] == 3 and torch.isfinite(torch.tensor(records[0]["return"]))


def test_the_config_precision_reaches_the_encoder():
    from torchrl_pqda.runner.config import compose
    from torchrl_pqda.runner.factories import make_agent, make_train_env

    cfg = compose("budget=smoke", "precision=bf16", "algo=sac")
    encoder = make_agent(cfg, make_train_env(cfg)).encoder.module
    assert encoder.precision == "bf16" and encoder.channels_last
