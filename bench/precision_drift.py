"""How far bf16 training drifts from fp32 over many updates, against the drift rounding alone causes.

One seeded PQDA agent per setting, all from the same initial weights, trained on the same sequence of batches
(one buffer of random-policy cartpole frames with GMM masks, refilled identically per setting, every sample and
update seeded alike):

- ``fp32``: the reference (NCHW);
- ``fp32 channels-last``: the same arithmetic summed in another order: how far rounding alone drifts;
- ``fp32 other samples``: fp32 with other actor samples (the TD target's next actions, the actor loss's): how
  far SGD's own noise moves the terms;
- ``bf16``: the fast setting (bf16 encoder, channels-last).

The update's terms are averaged over windows of updates; a bf16 drift within the controls' is noise, one
beyond them that keeps its sign is a bias that bf16 puts into training. At the end, the fp32 agent's weights
are also evaluated in each precision on ``--check-batches`` fresh batches, nothing stepped: the signed change
bf16 makes to the consistency term and its gradient for the same weights and batch.

    python -m bench.precision_drift --threads 1 [--updates 200] [--window 25] [--out results/bench]
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import torch
from hydra import compose, initialize_config_dir
from torchrl.collectors import Collector

from bench._timing import bench_command
from torchrl_pqda.data.replay import select_stored
from torchrl_pqda.modules import PixelEncoder
from torchrl_pqda.runner.factories import make_agent, make_buffer, make_train_env

SETTINGS = {"fp32": ("fp32", False), "fp32 channels-last": ("fp32", True), "fp32 other samples": ("fp32", False),
            "bf16": ("bf16", True)}
ACTOR_SEED = {"fp32 other samples": 30_000}  # seed base of the actor samples; 20_000 for the others
TERMS = ("loss_qvalue", "loss_paqc", "q_gap", "q_mean", "entropy", "loss_actor")
CHECK_TERMS = ("loss_paqc", "q_gap", "loss_qvalue", "q_mean")


def config(precision: str, channels_last: bool):
    root = Path(__file__).resolve().parents[1]
    with initialize_config_dir(str(root / "configs"), version_base="1.3"):
        return compose("config", overrides=["algo=pqda", "buffer.prefetch=0", f"precision={precision}",
                                            f"agent.channels_last={channels_last}"])


def collect(steps: int) -> list:
    """``steps`` random-policy transitions of the default env (with its GMM masks), as the buffer stores them."""
    cfg = config("fp32", False)
    env = make_train_env(cfg)
    collector = Collector(env, None, frames_per_batch=1, total_frames=steps, auto_register_policy_transforms=False)
    data = [select_stored(b).clone() for b in collector]
    collector.shutdown()
    return data


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--updates", type=int, default=200)
    p.add_argument("--window", type=int, default=25)
    p.add_argument("--steps", type=int, default=400, help="random-policy agent steps in the buffer")
    p.add_argument("--check-batches", type=int, default=8, help="batches of the same-weights check at the end")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--out", default="results/bench")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    args.load_before = os.getloadavg()
    data = collect(args.steps)
    scratch = Path(tempfile.mkdtemp(prefix="precision_drift-"))
    runs = {}
    for name, (precision, channels_last) in SETTINGS.items():
        cfg = config(precision, channels_last)
        torch.manual_seed(0)  # the same initial weights in every setting
        agent = make_agent(cfg, make_train_env(cfg))
        buffer = make_buffer(cfg, scratch_dir=str(scratch / name.replace(" ", "_")))
        for step in data:
            buffer.extend(step)
        runs[name] = (agent, buffer)
    history = {name: [] for name in SETTINGS}
    first = {}
    for i in range(args.updates):  # round-robin: every setting gets update i on the same batch
        for name, (agent, buffer) in runs.items():
            torch.manual_seed(10_000 + i)
            batch = buffer.sample()
            first.setdefault(i, batch["pixels_aug"])
            if not torch.equal(first[i], batch["pixels_aug"]):
                raise RuntimeError(f"update {i}: {name} sampled another batch than fp32")
            torch.manual_seed(ACTOR_SEED.get(name, 20_000) + i)  # the same actor samples, but in the control
            history[name].append(agent.update(batch))
        first.pop(i)
    agent, buffer = runs["fp32"]
    same = same_weights(agent, buffer, args.check_batches)
    shutil.rmtree(scratch, ignore_errors=True)
    write(args, history, same)


CHECKED = {"fp32 channels-last": ("fp32", True), "bf16": ("bf16", True)}


def terms_and_grads(agent, batch, seed: int, precision: str, channels_last: bool) -> tuple[dict, torch.Tensor]:
    """The update's terms on ``batch`` with the encoder in ``precision`` (same weights), and the gradient of
    ``loss_paqc`` over the encoder and Q heads (one flat fp64 vector); nothing is stepped."""
    agent = copy.deepcopy(agent)
    for module in agent.modules():
        if isinstance(module, PixelEncoder):
            module.set_precision(precision, channels_last)
    torch.manual_seed(seed)
    out = agent.losses(batch.clone())
    params = [*agent.encoder.parameters(), *agent.loss.qvalue_network_params.values(True, True)]
    grads = torch.autograd.grad(out["loss_paqc"], params, allow_unused=True)
    flat = torch.cat([(torch.zeros_like(p) if g is None else g).flatten() for p, g in zip(params, grads)])
    return {t: float(out[t].detach()) for t in CHECK_TERMS}, flat.double()


def same_weights(agent, buffer, batches: int) -> dict:
    """bf16 (and the channels-last control) against fp32 on the same weights and batches: per batch, the signed
    relative change of each term, and of the ``loss_paqc`` gradient its norm ratio and cosine."""
    rows = {name: {"rel": {t: [] for t in CHECK_TERMS}, "grad_norm_ratio": [], "grad_cos": []} for name in CHECKED}
    for j in range(batches):
        torch.manual_seed(50_000 + j)
        batch = buffer.sample()
        ref, g_ref = terms_and_grads(agent, batch, 60_000 + j, "fp32", False)
        for name, (precision, channels_last) in CHECKED.items():
            val, g = terms_and_grads(agent, batch, 60_000 + j, precision, channels_last)
            for t in CHECK_TERMS:
                rows[name]["rel"][t].append((val[t] - ref[t]) / max(abs(ref[t]), 1e-12))
            rows[name]["grad_norm_ratio"].append(float(g.norm() / g_ref.norm().clamp_min(1e-30)))
            rows[name]["grad_cos"].append(float(torch.nn.functional.cosine_similarity(g, g_ref, 0)))
    return rows


def mean_se(values: list[float]) -> str:
    v = np.asarray(values)
    se = v.std(ddof=1) / np.sqrt(len(v)) if len(v) > 1 else float("nan")
    return f"{v.mean():+.2%} ± {se:.2%}"


def write(args, history: dict[str, list[dict]], same: dict) -> None:
    windows = range(0, args.updates, args.window)
    means = {name: {t: [float(np.mean([m[t] for m in h[w:w + args.window]])) for w in windows] for t in TERMS}
             for name, h in history.items()}
    cmd = bench_command()
    lines = [f"Command: `{cmd}`", "",
             (f"torch {torch.__version__}, {torch.get_num_threads()} threads; PQDA (the default config: batch 64), "
              f"{args.updates} updates on the same batches from the same initial weights, {args.steps} random-policy "
              f"agent steps in the buffer. Each cell: the term's mean over a window of {args.window} updates; in "
              "brackets, its relative difference to fp32's."), "",
             "Load average (1, 5, 15 min; 2 cores): before " + " ".join(f"{x:.1f}" for x in args.load_before)
             + ", after " + " ".join(f"{x:.1f}" for x in os.getloadavg()) + ".", ""]
    for term in TERMS:
        lines += [f"| {term}, updates | " + " | ".join(SETTINGS) + " |", "|---|" + "---:|" * len(SETTINGS)]
        for j, w in enumerate(windows):
            ref = means["fp32"][term][j]
            cells = [f"{means[n][term][j]:.4g}" + ("" if n == "fp32" else
                                                    f" ({(means[n][term][j] - ref) / max(abs(ref), 1e-12):+.1%})")
                     for n in SETTINGS]
            lines.append(f"| {w + 1}-{min(w + args.window, args.updates)} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += [(f"Same weights (the fp32 agent's after {args.updates} updates), {args.check_batches} fresh batches, "
               "nothing stepped: mean ± standard error over batches of the signed relative change against fp32; "
               "for the gradient of loss_paqc over the encoder and Q heads, its norm ratio and cosine to fp32's."), "",
              "| setting | " + " | ".join(CHECK_TERMS) + " | loss_paqc grad norm / fp32 | cosine |",
              "|---|" + "---:|" * (len(CHECK_TERMS) + 2)]
    for name, r in same.items():
        lines.append(f"| {name} | " + " | ".join(mean_se(r["rel"][t]) for t in CHECK_TERMS)
                     + f" | {np.mean(r['grad_norm_ratio']):.4f} | {np.mean(r['grad_cos']):.5f} |")
    lines.append("")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "precision_drift.md").write_text("\n".join(lines))
    (out / "precision_drift.json").write_text(json.dumps({"command": cmd, "window_means": means, "same_weights": same}, indent=2))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
