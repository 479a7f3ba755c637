"""Checkpoints (runner/checkpoint.py): a kill at any instant loses nothing, a resumed run restores the buffer
row by row and the prefetcher's stream, bad or damaged files are named, a full disk is an OSError."""

import os
import re
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded, TensorDictReplayBuffer

from torchrl_pqda import RandomShift
from torchrl_pqda.agents import PixelSAC, SACConfig
from torchrl_pqda.data import SeededPrefetcher, make_replay_buffer
from torchrl_pqda.runner import checkpoint as ckpt_module
from torchrl_pqda.runner.checkpoint import load_policy, load_run, sampling_generators, save_run
from torchrl_pqda.runner.config import compose
from torchrl_pqda.runner.config_checks import (
    ConfigError,
    check_run_dir,
)
from torchrl_pqda.runner.counters import RunCounters
from torchrl_pqda.runner.run_logs import truncate_csv_logs

ROOT = Path(__file__).resolve().parents[2]


def config(*overrides):
    return compose("budget=smoke", *overrides)


def small_agent(seed=0):
    torch.manual_seed(seed)
    return PixelSAC(Bounded(-1, 1, shape=(1,)), 9, 84, SACConfig(hidden_dim=16, num_filters=4, encoder_layers=1))


def stack(i):
    """The stacked pixels of agent step ``i`` of one episode: frames i-2, i-1, i (same-padded), frame j all j."""
    return torch.cat([torch.full((3, 8, 8), max(j, 0), dtype=torch.uint8) for j in (i - 2, i - 1, i)])


def transitions(start, n):
    """Steps ``start`` .. ``start + n - 1`` of one episode (frame ``i + 1`` is step ``i``'s next frame)."""
    steps = range(start, start + n)
    return TensorDict(pixels=torch.stack([stack(i) for i in steps]),
                      next=TensorDict(pixels=torch.stack([stack(i + 1) for i in steps]),
                                      done=torch.zeros(n, 1, dtype=torch.bool)), batch_size=[n])


def stored_rows(buffer):
    """The frames the buffer holds, one per row (the episode's first frame, then each step's next frame)."""
    rows = buffer.storage.get(torch.arange(len(buffer)))
    return sorted(rows["next", "pixels"][:, -1, 0, 0].tolist())


# ----------------------------------------------------------------------------- checkpoint + buffer atomically
class Killed(BaseException):
    """What a kill -9 does to the save: it stops there (BaseException, so nothing in the save catches it)."""


SAVE_STEPS = [  # every file-system step save_run takes (old and new layouts), patched one at a time
    (TensorDictReplayBuffer, "dumps"), (ckpt_module.shutil, "rmtree"), (Path, "rename"), (Path, "replace"),
    (Path, "write_text"), (ckpt_module.torch, "save"),
]


def kill_at(monkeypatch, target, name, nth):
    """Make the ``nth`` call of ``target.name`` do half its work (or none) and raise :class:`Killed`."""
    real = getattr(target, name)
    calls = {"n": 0}

    def dying(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == nth:
            if name in ("dumps", "save"):  # a kill mid-write: the file or folder is left half written
                real(*args, **kwargs)
                victim = Path(args[1])
                if victim.is_file():
                    victim.write_bytes(victim.read_bytes()[: victim.stat().st_size // 2])
                else:
                    (victim / "storage" / "storage_metadata.json").unlink()
            raise Killed(f"killed at call {nth} of {name}")
        return real(*args, **kwargs)

    monkeypatch.setattr(target, name, dying)
    return calls


@pytest.mark.parametrize("target,name", SAVE_STEPS, ids=[n for _, n in SAVE_STEPS])
def test_a_kill_at_any_step_of_a_save_leaves_a_complete_pair(tmp_path, target, name):
    # a run with its checkpoint and buffer at 4 rows, then a save of 7 rows that is killed at each step in turn
    for nth in range(1, 6):
        run = tmp_path / f"{name}{nth}"
        agent, buffer = small_agent(), make_replay_buffer(16, 2)
        buffer.extend(transitions(0, 4))
        save_run(run, agent, {"env": {"image_size": 84}}, RunCounters(frames=4), buffer)
        buffer.extend(transitions(4, 3))
        with pytest.MonkeyPatch.context() as mp:
            calls = kill_at(mp, target, name, nth)
            try:
                save_run(run, agent, {"env": {"image_size": 84}}, RunCounters(frames=7), buffer)
                killed = False
            except Killed:
                killed = True
        fresh = make_replay_buffer(16, 2)
        counters = load_run(run, small_agent(1), fresh)
        assert stored_rows(fresh) == list(range(counters.frames + 1)), (name, nth)  # the pair matches
        if not killed:  # the save has fewer than nth such steps: it completed
            assert nth > 1 and counters.frames == 7 and calls["n"] < nth
            break


def test_two_kills_resume_the_previous_pair(tmp_path):
    agent, buffer = small_agent(), make_replay_buffer(16, 2)
    buffer.extend(transitions(0, 4))
    save_run(tmp_path, agent, {"env": {"image_size": 84}}, RunCounters(frames=4), buffer)
    buffer.extend(transitions(4, 3))
    # kill while checkpoint.pt.tmp is written: the buffer of the new generation is complete, checkpoint.pt is old
    with pytest.MonkeyPatch.context() as mp:
        kill_at(mp, ckpt_module.torch, "save", 1)  # checkpoint.pt.tmp half written
        with pytest.raises(Killed):
            save_run(tmp_path, agent, {"env": {"image_size": 84}}, RunCounters(frames=7), buffer)
    fresh = make_replay_buffer(16, 2)
    assert load_run(tmp_path, small_agent(1), fresh).frames == 4 and stored_rows(fresh) == [0, 1, 2, 3, 4]
    assert [p.name for p in tmp_path.glob("buffer*")] == ["buffer-000001"]  # the orphan was removed
    # the second kill (between removing buffer/ and renaming buffer.tmp) has no counterpart: the folder a
    # checkpoint names is never removed before the next checkpoint replaces it; a missing one is named
    save_run(tmp_path, agent, {"env": {"image_size": 84}}, RunCounters(frames=7), buffer)
    (tmp_path / "buffer-000002").rename(tmp_path / "buffer-000002.tmp")
    with pytest.raises(FileNotFoundError, match="buffer-000002"):
        load_run(tmp_path, small_agent(1), make_replay_buffer(16, 2))


def test_a_resumed_run_writes_its_own_storage_never_the_checkpoints_buffer(tmp_path):
    buffer = make_replay_buffer(16, 2)
    buffer.extend(transitions(0, 4))
    save_run(tmp_path, small_agent(), {"env": {"image_size": 84}}, RunCounters(frames=4), buffer)
    fresh = make_replay_buffer(16, 2)
    load_run(tmp_path, small_agent(1), fresh)
    fresh.extend(transitions(40, 8))
    again = make_replay_buffer(16, 2)
    load_run(tmp_path, small_agent(1), again)
    assert stored_rows(again) == [0, 1, 2, 3, 4]


# --------------------------------------------------------------------------------- resume refuses another run


def test_load_run_checks_the_config_before_loading_anything(tmp_path):
    stored = small_agent()
    save_run(tmp_path, stored, {**config_dict(), "seed": 0}, RunCounters(frames=8))
    fresh = small_agent(1)
    before = [p.clone() for p in fresh.parameters()]
    with pytest.raises(ConfigError, match="seed=0, now seed=3"):
        load_run(tmp_path, fresh, cfg={**config_dict(), "seed": 3})
    assert all(torch.equal(a, b) for a, b in zip(before, fresh.parameters()))  # nothing was loaded


def config_dict(*overrides):
    from omegaconf import OmegaConf

    return OmegaConf.to_container(config(*overrides), resolve=True)


# ------------------------------------------------------------------------------------- the prefetcher's state
def test_a_loaded_prefetcher_state_continues_the_same_stream(tmp_path):
    def stream():
        buffer = make_replay_buffer(64, 4, transforms=[RandomShift(seed=11)])
        return buffer, SeededPrefetcher(buffer, depth=2, seed=5)

    buffer, batches = stream()
    batches.extend(transitions(0, 10))
    _ = [batches.sample() for _ in range(3)]
    save_run(tmp_path, small_agent(), {"env": {"image_size": 84}}, RunCounters(frames=10), buffer, prefetcher=batches)
    expected = [batches.sample()["pixels"] for _ in range(4)]
    resumed_buffer, resumed = stream()
    load_run(tmp_path, small_agent(1), resumed_buffer, prefetcher=resumed)
    assert all(torch.equal(a, resumed.sample()["pixels"]) for a in expected)
    # a checkpoint without its buffer (checkpoint.save_buffer=false): the stream goes on from new rows
    save_run(tmp_path / "nobuffer", small_agent(), {"env": {"image_size": 84}}, RunCounters(frames=10), prefetcher=batches)
    empty_buffer, empty = stream()
    load_run(tmp_path / "nobuffer", small_agent(1), empty_buffer, prefetcher=empty)
    empty.extend(transitions(0, 3))
    assert empty.sample()["pixels"].shape == (4, 9, 8, 8)


# ------------------------------------------------------------------------------------------------ scratch_dir
def test_runs_sharing_a_scratch_dir_own_a_subfolder_and_leave_nothing(tmp_path, monkeypatch):
    from torchrl_pqda.runner import factories

    exits = []
    monkeypatch.setattr(factories.atexit, "register", lambda fn, *a, **k: exits.append((fn, a, k)))
    scratch = tmp_path / "scratch"

    def buffer_of(run_dir):
        buffer = factories.make_buffer(config("algo=sac", f"buffer.scratch_dir={scratch}", f"run_dir={run_dir}"))
        buffer.extend(transitions(0, 3))
        return buffer

    first, second = buffer_of(tmp_path / "a"), buffer_of(tmp_path / "b")  # the same scratch_dir, two runs
    assert len(first) == len(second) == 4 and len(list(scratch.iterdir())) == 2
    again = buffer_of(tmp_path / "a")  # a resume (or a killed run's rerun) reopens its own subfolder
    assert len(again) == 4 and len(list(scratch.iterdir())) == 2
    for fn, args, kwargs in exits:  # what the process does at exit
        fn(*args, **kwargs)
    assert not scratch.exists()  # the subfolders, then the emptied scratch folder


# -------------------------------------------------------------------------------------------- files are named


def test_unreadable_checkpoints_name_the_path(tmp_path):
    good = tmp_path / "good.pt"
    ckpt_module.save_agent_checkpoint(good, small_agent(), {"env": {"image_size": 84}})
    cases = {"truncated.pt": good.read_bytes()[:5000], "empty.pt": b"", "text.pt": b"not a checkpoint\n"}
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
    torch.save({"weights": torch.zeros(2)}, tmp_path / "foreign.pt")
    for name, message in [("truncated.pt", "cannot be read"), ("empty.pt", "is empty"),
                          ("text.pt", "cannot be read"), ("foreign.pt", r"not a checkpoint .*lacks \['cfg'")]:
        with pytest.raises(ValueError, match=rf"'{re.escape(str(tmp_path / name))}' .*{message}"):
            load_policy(tmp_path / name)


def test_a_new_run_refuses_a_used_run_dir_and_resume_drops_what_a_killed_run_logged_after(tmp_path):
    check_run_dir(tmp_path / "fresh", resume=False)
    (tmp_path / "hydra").mkdir()
    check_run_dir(tmp_path, resume=False)  # hydra's own folder is not a run
    with pytest.raises(ConfigError, match="no checkpoint.pt"):
        check_run_dir(tmp_path, resume=True)
    scalars = tmp_path / "scalars"
    (scalars / "eval").mkdir(parents=True)
    (scalars / "train").mkdir()
    (scalars / "eval" / "return_train.csv").write_text("96,10.0\n192,20.0\n")
    (scalars / "train" / "loss_qvalue.csv").write_text("96,1.0\n144,2.0\n192,3.0\n200,4.0\n")
    with pytest.raises(ConfigError, match="already holds a run .*scalars.*resume=true continues it"):
        check_run_dir(tmp_path, resume=False)
    # resumed from the checkpoint at 192 frames, saved before its evaluation at 192 finished
    assert truncate_csv_logs(tmp_path, frames=192, evaluated=96) == 2
    assert (scalars / "eval" / "return_train.csv").read_text() == "96,10.0\n"
    assert (scalars / "train" / "loss_qvalue.csv").read_text() == "96,1.0\n144,2.0\n192,3.0\n"


def test_resume_restores_the_buffer_row_by_row(tmp_path):
    """The recipe's buffer (pqda: frames, GMM masks, actions), saved with a run and loaded into a fresh one, holds
    the same rows: every stacked frame, mask and action. Fails when resume loads no buffer or another one (made
    as a bug in a copy: ``load_run`` skipping the buffer; this test failed on the length)."""
    from torchrl.modules import RandomPolicy

    from torchrl_pqda.data.replay import select_stored
    from torchrl_pqda.runner.factories import make_buffer, make_collector, make_train_env

    cfg = config("algo=pqda", "env.image_size=32", "env.action_repeat=100", "collect.frames=4800",
                 "buffer.prefetch=0", "augment.pool_size=8")
    env = make_train_env(cfg)
    buffer = make_buffer(cfg, scratch_dir=str(tmp_path / "a"))
    for batch in make_collector(cfg, RandomPolicy(env.action_spec), total_frames=15, env=env):
        buffer.extend(select_stored(batch))
    agent = small_agent()
    save_run(tmp_path / "run", agent, {"env": {"image_size": 84}}, RunCounters(frames=15), buffer)
    fresh = make_buffer(cfg, scratch_dir=str(tmp_path / "b"))
    load_run(tmp_path / "run", small_agent(1), fresh)
    assert len(fresh) == len(buffer) == 17  # 15 steps of 10-step episodes: two episode starts
    rows, back = buffer.storage.get(torch.arange(len(buffer))), fresh.storage.get(torch.arange(len(fresh)))
    for key in ("pixels", "mask", "action", ("next", "pixels"), ("next", "mask"), ("next", "reward")):
        assert torch.equal(back[key], rows[key]), key
    assert rows["mask"].float().mean() > 0  # real masks were compared


@pytest.mark.parametrize("damage", ["truncate", "zero_block", "delete"])
def test_a_damaged_buffer_file_is_refused_at_resume_naming_it(tmp_path, damage):
    """Before: a truncated pixels.memmap trained on with zeros and no warning; a deleted memmap loaded, then
    failed at the first sample with an AttributeError."""
    from torchrl_pqda.data.integrity import BufferDamaged

    agent, buffer = small_agent(), make_replay_buffer(16, 2)
    buffer.extend(transitions(0, 6))
    save_run(tmp_path, agent, {"env": {"image_size": 84}}, RunCounters(frames=6), buffer)
    target = next(p for p in (tmp_path / "buffer-000001").rglob("*.memmap") if "pixels" in p.name)
    data = target.read_bytes()
    if damage == "truncate":
        target.write_bytes(data[: len(data) // 3])
    elif damage == "zero_block":
        start = next(i for i, byte in enumerate(data) if byte)  # a block that held frames
        target.write_bytes(data[:start] + bytes(256) + data[start + 256:])
    else:
        target.unlink()
    with pytest.raises(BufferDamaged, match=target.name):
        load_run(tmp_path, small_agent(1), make_replay_buffer(16, 2))


# ------------------------------------------------------------------------------------------------------- disk


def test_a_full_disk_is_an_oserror_naming_the_file_not_a_sigbus(tmp_path, monkeypatch):
    import errno

    def full(fd, offset, size):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "posix_fallocate", full)
    buffer = make_replay_buffer(16, 2, scratch_dir=str(tmp_path / "scratch"))
    with pytest.raises(OSError, match=r"no room for .* of the replay buffer at .*scratch.*No space left"):
        buffer.extend(transitions(0, 4))


def test_a_failed_save_names_the_path_and_leaves_the_previous_pair_whole(tmp_path, monkeypatch):
    agent, buffer = small_agent(), make_replay_buffer(16, 2)
    buffer.extend(transitions(0, 4))
    save_run(tmp_path, agent, {"env": {"image_size": 84}}, RunCounters(frames=4), buffer)
    buffer.extend(transitions(4, 3))
    import torchrl_pqda.data.frame_stack_buffer as fsb

    def no_room(needs, what=""):
        raise OSError("not enough disk for this run at the test's folder")

    with monkeypatch.context() as mp:
        mp.setattr(fsb, "check_disk_space", no_room)
        with pytest.raises(OSError, match=r"saving the replay buffer to .*buffer-000002\.\d+\.tmp.* failed: not enough"):
            save_run(tmp_path, agent, {"env": {"image_size": 84}}, RunCounters(frames=7), buffer)
    with monkeypatch.context() as mp:
        mp.setattr(ckpt_module.torch, "save", lambda *a, **k: (_ for _ in ()).throw(RuntimeError("basic_ios::clear")))
        with pytest.raises(OSError, match=r"writing the checkpoint .*checkpoint\.pt\.\d+\.tmp.* MB free there"):
            save_run(tmp_path, agent, {"env": {"image_size": 84}}, RunCounters(frames=7), buffer)
    assert not list(tmp_path.glob("*.tmp"))  # no partial files beside the previous pair
    fresh = make_replay_buffer(16, 2)
    assert load_run(tmp_path, small_agent(1), fresh).frames == 4 and stored_rows(fresh) == [0, 1, 2, 3, 4]


def test_save_and_load_run_restore_rng_and_buffer(tmp_path):
    agent = PixelSAC(Bounded(-1, 1, shape=(1,)), 9, 84, SACConfig(hidden_dim=16))
    buffer = make_replay_buffer(10, 2, transforms=[RandomShift(seed=0)])
    frames = torch.randint(0, 256, (4, 9, 84, 84), dtype=torch.uint8)
    buffer.extend(TensorDict(pixels=frames, next=TensorDict(pixels=frames, done=torch.zeros(4, 1, dtype=torch.bool)),
                             batch_size=[4]))  # 4 steps of one episode: 5 stored frames
    cfg = {"env": {"image_size": 84}}
    save_run(tmp_path, agent, cfg, RunCounters(frames=32, updates=3), buffer)
    expected_aug = sampling_generators(buffer)[0].get_state()
    expected_torch = torch.rand(3)

    sampling_generators(buffer)[0].manual_seed(123)
    fresh = PixelSAC(Bounded(-1, 1, shape=(1,)), 9, 84, SACConfig(hidden_dim=16))
    fresh_buffer = make_replay_buffer(10, 2, transforms=[RandomShift(seed=5)])
    counters = load_run(tmp_path, fresh, fresh_buffer)
    assert (counters.frames, counters.updates, counters.evaluated) == (32, 3, 0)
    assert len(fresh_buffer) == 5
    assert torch.equal(sampling_generators(fresh_buffer)[0].get_state(), expected_aug)
    assert torch.equal(torch.rand(3), expected_torch)
    for a, b in zip(agent.state_dict().values(), fresh.state_dict().values()):
        assert torch.equal(a, b)
