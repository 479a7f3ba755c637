"""Update time of pixel SAC compositions and presets, fp32 against the fast setting, as ratios in the same run.

1. ``naive``: the encoder inside the actor and the Q network given to a plain ``SACLoss`` (it then runs per Q
   copy, for the actor, and for the target) vs ``sac``: ours, the encoder once per batch outside the loss.
2. ``sac``, ``svea``, ``pqda`` updates (batches already augmented: augmentation is timed in
   ``bench/augment_speed.py``), with the least extra work PQDA needs over SAC as a bound: one more encoder
   forward+backward on the augmented batch, plus the Q heads on it. Each in ``fp32`` (NCHW, the reference)
   and in the fast setting (``--precision``, default ``auto``, with channels-last; ``--compile`` adds a
   compiled variant); the encoder alone also in the two halves of the fast setting (layout, precision).
3. End to end (collection with masks, store, sample + augment, update; the recipe's default config) per 10k
   frames, fp32 against the fast setting, and the fast setting with ``--e2e-threads`` torch threads.

Variants are timed round-robin (one call of each per round) so that load drift hits them alike.

    python -m bench.update_speed --threads 1 [--batch 128] [--rounds 5] [--e2e-steps 64] [--out results/bench]
    python -m bench.update_speed --device cuda --rounds 20  # on a GPU (bench/gpu_check.sh runs it)
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import torch
from tensordict import TensorDict
from tensordict.nn import ProbabilisticTensorDictSequential, TensorDictModule, TensorDictSequential

from bench._timing import bench_command, time_round_robin
from torchrl_pqda.agents import PixelSAC, SACConfig
from torchrl_pqda.envs import make_env
from torchrl_pqda.modules import PixelEncoder, make_actor, make_qvalue
from torchrl_pqda.objectives import PixelSACLoss
from torchrl_pqda.objectives._sac_internals import twin_q
from torchrl_pqda.precision import resolve_precision

UPDATES = ("sac", "svea", "pqda")


def fake_batch(n: int, spec, device: torch.device) -> TensorDict:
    pix = lambda: torch.randint(0, 256, (n, 9, 84, 84), dtype=torch.uint8)
    nxt = TensorDict(pixels=pix(), reward=torch.rand(n, 1), done=torch.zeros(n, 1, dtype=torch.bool),
                     terminated=torch.zeros(n, 1, dtype=torch.bool), batch_size=[n])
    return TensorDict(pixels=pix(), pixels_aug=pix(), action=spec.rand((n,)), next=nxt, batch_size=[n]).to(device)


def synced(fn, device: torch.device):
    """``fn`` followed by a CUDA synchronise, so a GPU call is timed to its end (not to its launch)."""
    if device.type != "cuda":
        return fn
    return lambda: (fn(), torch.cuda.synchronize(device))


def naive_update(spec, device):
    """Encoder inside the networks, plain SACLoss: what composing TorchRL's pieces directly gives."""
    def encoder():
        return TensorDictModule(PixelEncoder(9, 84), in_keys=["pixels"], out_keys=["feature"])

    heads = make_actor(spec).module  # [loc/scale net, TanhNormal]
    actor = ProbabilisticTensorDictSequential(encoder(), *heads)
    qvalue = TensorDictSequential(encoder(), make_qvalue(spec))
    loss = PixelSACLoss(actor, qvalue, loss_function="l2", alpha_init=0.1, action_spec=spec)
    loss.make_value_estimator(gamma=0.99)
    loss.to(device)
    optim = torch.optim.Adam(loss.parameters(), lr=1e-3)

    def step(batch):
        out = loss(batch.exclude("pixels_aug"))
        total = out["loss_qvalue"] + out["loss_actor"] + out["loss_alpha"]
        optim.zero_grad()
        total.backward()
        optim.step()
    return step


def agent_update(spec, algo: str, setting: dict, device):
    consistency = {"sac": "none", "svea": "svea", "pqda": "paqc"}[algo]
    views = {"pixels": "feature"} if algo == "sac" else {"pixels": "feature", "pixels_aug": "feature_aug"}
    compute = {k: setting[k] for k in ("precision", "channels_last", "compile") if k in setting}
    agent = PixelSAC(spec, 9, 84, SACConfig(consistency=consistency, views=views, **compute)).to(device)
    keep = list(views)

    def step(batch):
        agent.update(batch.select(*keep, "action", "next"))
    return step


def encoder_fb(batch, setting: dict):
    """Encoder forward+backward on one batch: the extra encoder work PQDA's second view costs."""
    enc = PixelEncoder(9, 84, precision=setting["precision"], channels_last=setting["channels_last"])
    enc.to(batch.device)
    if setting.get("compile"):
        enc.compile()
    return lambda: enc(batch["pixels_aug"]).sum().backward()


def heads_fb(agent_loss, batch):
    """The twin Q heads forward+backward on one batch of features (fp32 in every setting)."""
    def step():
        feat = torch.randn(batch.shape[0], 50, device=batch.device, requires_grad=True)
        td = TensorDict(feature=feat, action=batch["action"], batch_size=batch.shape)
        twin_q(agent_loss, td).sum().backward()
    return step


def pipeline(algo: str, setting: dict, warm: int, device: torch.device):
    """The recipe's loop for ``algo`` (collect + mask + store + sample/augment + update), as a step function."""
    from hydra import compose, initialize_config_dir
    from torchrl.collectors import Collector

    from torchrl_pqda.data.replay import select_stored
    from torchrl_pqda.runner.factories import make_agent, make_buffer, make_train_env

    root = Path(__file__).resolve().parents[1]
    with initialize_config_dir(str(root / "configs"), version_base="1.3"):
        cfg = compose("config", overrides=[f"algo={algo}", "buffer.prefetch=0", f"precision={setting['precision']}",
                                           f"agent.channels_last={setting['channels_last']}"])
    env = make_train_env(cfg)
    agent = make_agent(cfg, env, device)
    scratch = tempfile.mkdtemp(prefix="update_speed-")  # one memmap folder per pipeline
    buffer = make_buffer(cfg, scratch_dir=scratch)
    collector = Collector(env, agent.policy, frames_per_batch=1, total_frames=-1, init_random_frames=warm,
                          device=device, auto_register_policy_transforms=False)
    batches = iter(collector)
    for _ in range(warm):  # random actions: fill the buffer past one batch
        buffer.extend(select_stored(next(batches)).cpu())

    def steps(n: int) -> None:
        for _ in range(n):
            buffer.extend(select_stored(next(batches)).cpu())
            agent.update(buffer.sample().to(device))
    def close() -> None:
        collector.shutdown()
        shutil.rmtree(scratch, ignore_errors=True)
    return steps, close, cfg.env.action_repeat


def end_to_end(algo: str, settings: dict[str, dict], steps: int, chunk: int, device: torch.device):
    """Seconds per agent step of each setting (timed round-robin in chunks of ``chunk`` steps), action repeat."""
    pipes = {name: pipeline(algo, s, 128, device) for name, s in settings.items()}
    times: dict[str, list[float]] = {name: [] for name in settings}
    default_threads = torch.get_num_threads()
    for r in range(1 + -(-steps // chunk)):  # one warm-up chunk each
        for name, (run, _, _) in pipes.items():
            torch.set_num_threads(settings[name].get("threads") or default_threads)
            t0 = time.perf_counter()
            synced(functools.partial(run, chunk), device)()
            if r:
                times[name].append((time.perf_counter() - t0) / chunk)
    torch.set_num_threads(default_threads)
    for _, close, _ in pipes.values():
        close()
    repeat = next(iter(pipes.values()))[2]
    return {name: statistics.median(v) for name, v in times.items()}, repeat


def device_name(device: torch.device) -> str:
    return torch.cuda.get_device_name(device) if device.type == "cuda" else "CPU"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--batch", type=int, default=128)
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--precision", default="auto", choices=["bf16", "auto", "fp32"], help="of the fast setting")
    p.add_argument("--compile", action="store_true", help="also time the fast setting with a compiled encoder")
    p.add_argument("--skip-naive", action="store_true", help="leave out the naive composition (the slowest)")
    p.add_argument("--e2e-steps", type=int, default=64, help="agent steps timed end to end per setting (0: skip)")
    p.add_argument("--e2e-chunk", type=int, default=8, help="agent steps per round-robin turn end to end")
    p.add_argument("--e2e-algo", default="pqda")
    p.add_argument("--e2e-threads", type=int, default=2, help="torch threads of the extra end-to-end row (0: none)")
    p.add_argument("--out", default="results/bench")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    p.add_argument("--device", default="cpu", help="cpu or cuda[:i]")
    args = p.parse_args()
    device = torch.device(args.device)
    if args.threads:
        torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    spec = make_env("cartpole-swingup", render_quality="fast").action_spec
    batch = fake_batch(args.batch, spec, device)
    fp32 = {"precision": "fp32", "channels_last": False}
    fast = {"precision": args.precision, "channels_last": True}
    settings = {"fp32": fp32, "fast": fast}
    if args.compile:
        settings["fast+compile"] = {**fast, "compile": True}
    fns = {} if args.skip_naive else {"naive": naive_update(spec, device)}
    for name, s in settings.items():
        fns.update({f"{algo} {name}": agent_update(spec, algo, s, device) for algo in UPDATES})
    fns = {k: (lambda f=f: f(batch.clone())) for k, f in fns.items()}
    fast_dtype = str(resolve_precision(args.precision, device)).removeprefix("torch.")
    halves = {"fp32 channels-last": {**fp32, "channels_last": True},
              f"{fast_dtype} NCHW": {**fast, "channels_last": False}}
    for name, s in {**settings, **halves}.items():
        fns[f"encoder_fb {name}"] = encoder_fb(batch, s)
    probe = PixelSAC(spec, 9, 84, SACConfig()).to(device)
    fns["heads_fb"] = heads_fb(probe.loss, batch)
    fns = {k: synced(f, device) for k, f in fns.items()}
    t_compile = {}
    for name in [n for n in settings if "compile" in n]:  # first calls compile: time them apart
        t0 = time.perf_counter()
        fns[f"pqda {name}"]()
        t_compile[name] = time.perf_counter() - t0
    load = {"before": os.getloadavg()}
    t = time_round_robin(fns, args.rounds)
    load["after_updates"] = os.getloadavg()
    rows = {}
    if "naive" in t:
        rows["naive / sac (encoder inside the Q copies vs once per batch), fp32"] = t["naive"] / t["sac fp32"]
    for name in settings:
        bound = (t[f"sac {name}"] + t[f"encoder_fb {name}"] + t["heads_fb"]) / t[f"sac {name}"]
        rows[f"svea / sac, {name}"] = t[f"svea {name}"] / t[f"sac {name}"]
        rows[f"pqda / sac, {name}"] = t[f"pqda {name}"] / t[f"sac {name}"]
        rows[f"bound: (sac + encoder fwd+bwd + heads fwd+bwd) / sac, {name}"] = bound
        rows[f"pqda / bound, {name}"] = t[f"pqda {name}"] / t[f"sac {name}"] / bound
    for name in [n for n in settings if n != "fp32"]:
        for algo in UPDATES:
            rows[f"{algo} {name} / {algo} fp32"] = t[f"{algo} {name}"] / t[f"{algo} fp32"]
    for name in [n for n in {**settings, **halves} if n != "fp32"]:
        rows[f"encoder fwd+bwd {name} / fp32"] = t[f"encoder_fb {name}"] / t["encoder_fb fp32"]
    e2e, repeat = {}, 8
    if args.e2e_steps:
        e2e_settings = {"fp32": fp32, "fast": fast}
        if args.e2e_threads:
            e2e_settings[f"fast, {args.e2e_threads} threads"] = {**fast, "threads": args.e2e_threads}
        e2e, repeat = end_to_end(args.e2e_algo, e2e_settings, args.e2e_steps, args.e2e_chunk, device)
        load["after_end_to_end"] = os.getloadavg()
    write(args, t, rows, e2e, repeat, t_compile, load, fast_dtype, device)


def write(args, t, rows, e2e, repeat, t_compile, load, fast_dtype, device) -> None:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cmd = bench_command()
    fmt_load = "; ".join(f"{k.replace('_', ' ')} {' '.join(f'{x:.1f}' for x in v)}" for k, v in load.items())
    lines = [f"Command: `{cmd}`", "",
             (f"torch {torch.__version__}, {device_name(device)}, {torch.get_num_threads()} threads, batch "
              f"{args.batch}, median of "
              f"{args.rounds} round-robin rounds. fp32: NCHW, as before this setting existed; fast: "
              f"{fast_dtype} encoder (`--precision {args.precision}` here) + "
              "channels-last. Absolute times depend on machine load; the ratios are the result."), "",
             f"Load average (1, 5, 15 min; {os.cpu_count()} cores): {fmt_load}.", "",
             "| update | seconds |", "|---|---:|"]
    lines += [f"| {k} | {v:.3f} |" for k, v in t.items()]
    lines += ["", "| ratio | value |", "|---|---:|"] + [f"| {k} | {v:.2f} |" for k, v in rows.items()]
    if t_compile:
        lines += ["", "First (compiling) update: " + ", ".join(f"{k} {v:.0f} s" for k, v in t_compile.items())]
    if e2e:
        base = e2e["fp32"]
        lines += ["", (f"End to end ({args.e2e_algo}, cartpole-swingup, the recipe's default config: `cpu` budget, "
                       f"batch 64, fast rendering, masks, store, sample + augment, one update per agent step; "
                       f"{args.e2e_steps} steps per setting after a warm-up, round-robin in chunks of "
                       f"{args.e2e_chunk}):"), "",
                  "| setting | s / agent step | s / 10k frames | / fp32 |", "|---|---:|---:|---:|"]
        lines += [f"| {a} | {s:.3f} | {s * 10_000 / repeat:.0f} | {s / base:.2f} |" for a, s in e2e.items()]
    (out / "update_speed.md").write_text("\n".join(lines) + "\n")
    (out / "update_speed.json").write_text(json.dumps({
        "command": cmd, "load_average": load, "seconds": t, "ratios": rows, "compile_s": t_compile,
        "end_to_end_s_per_step": e2e, "action_repeat": repeat}, indent=2))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
