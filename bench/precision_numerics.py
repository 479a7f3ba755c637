"""What bf16 changes in one PQDA update: losses and gradients against fp32, same weights, same batch.

Three settings on one batch of real cartpole frames (random policy; the augmented view a random shift):

- ``fp32``: the reference;
- ``bf16 encoder``: what ``precision=bf16`` runs (the encoder's convs and projection in bf16, the rest fp32);
- ``bf16 autocast``: ``torch.autocast`` around the whole encoder + loss (heads, log-probs, targets in bf16 too).

Each is run at initialisation and with the Q heads' output bias raised by ``--q-offset`` (online and target
alike), so that Q values and TD targets have a trained critic's size, where bf16's 8 significant bits cost
most. As the scale of the noise SGD already lives with, the table also gives how much the fp32 gradient
changes between two minibatches of the same frames.

    python -m bench.precision_numerics [--batch 128] [--q-offset 300] [--out results/bench]
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import json
from pathlib import Path

import torch
from tensordict import TensorDict

from bench._timing import bench_command
from torchrl_pqda.agents import PixelSAC, SACConfig
from torchrl_pqda.envs import make_env
from torchrl_pqda.modules import PixelEncoder
from torchrl_pqda.precision import autocast
from torchrl_pqda.transforms.random_shift import RandomShift

LOSSES = ("loss_qvalue", "loss_paqc", "loss_actor", "loss_alpha", "entropy", "q_mean", "q_gap")
GROUPS = ("encoder", "qvalue", "actor", "log_alpha")


def frames(steps: int, seed: int = 0) -> TensorDict:
    env = make_env("cartpole-swingup", seed, render_quality="fast")
    torch.manual_seed(seed)
    return env.rollout(steps, break_when_any_done=False)


def batch_of(rollout: TensorDict, index: torch.Tensor) -> TensorDict:
    b = rollout[index]
    nxt = b["next"].select("pixels", "reward", "done", "terminated")
    td = TensorDict(pixels=b["pixels"], action=b["action"], next=nxt, batch_size=[len(index)])
    return RandomShift(["pixels"], ["pixels_aug"], seed=1)(td)


def one_update_grads(agent: PixelSAC, batch: TensorDict, setting: str) -> tuple[dict, dict]:
    """Loss terms and gradients of one full update (critic, consistency, actor, alpha), without stepping."""
    agent = copy.deepcopy(agent)
    bf16 = setting != "fp32"
    for module in agent.modules():
        if isinstance(module, PixelEncoder):
            module.set_precision("bf16" if setting == "bf16 encoder" else "fp32")
    ctx = autocast(torch.bfloat16) if setting == "bf16 autocast" else contextlib.nullcontext()
    torch.manual_seed(1)  # the same actor samples in every setting
    with ctx:
        out = agent.loss(agent.encode(batch.clone()))
    (out["loss_qvalue"] + out["loss_paqc"] + out["loss_actor"] + out["loss_alpha"]).backward()
    assert not bf16 or all(p.dtype == torch.float32 for p in agent.parameters())  # master weights stay fp32
    flat = lambda ps: torch.cat([p.grad.flatten() for p in ps]).double()
    grads = {
        "encoder": flat(agent.encoder.parameters()),
        "qvalue": flat(agent.loss.qvalue_network_params.values(True, True)),
        "actor": flat(agent.loss.actor_network_params.values(True, True)),
        "log_alpha": agent.loss.log_alpha.grad.flatten().double(),
    }
    return {k: float(out[k].detach()) for k in LOSSES}, grads


def offset_q(agent: PixelSAC, offset: float) -> PixelSAC:
    agent = copy.deepcopy(agent)
    with torch.no_grad():
        for params in (agent.loss.qvalue_network_params, agent.loss.target_qvalue_network_params):
            last_bias = [k for k in params.keys(True, True) if "bias" in str(k)][-1]
            params.get(last_bias).add_(offset)
    return agent


def rel(a: torch.Tensor, b: torch.Tensor) -> float:
    return float((a - b).norm() / a.norm().clamp_min(1e-30))


def cos(a: torch.Tensor, b: torch.Tensor) -> float:
    return float(torch.nn.functional.cosine_similarity(a, b, 0))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--batch", type=int, default=128)
    p.add_argument("--q-offset", type=float, default=300.0, help="added to the Q heads' output (trained size)")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--out", default="results/bench")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    rollout = frames(3 * args.batch)
    perm = torch.randperm(len(rollout), generator=torch.Generator().manual_seed(0))
    batch, other = batch_of(rollout, perm[: args.batch]), batch_of(rollout, perm[args.batch: 2 * args.batch])
    torch.manual_seed(0)
    spec = make_env("cartpole-swingup", render_quality="fast").action_spec_unbatched
    init = PixelSAC(spec, 9, 84, SACConfig(consistency="paqc"))
    results, lines = {}, []
    for name, agent in (("at initialisation", init), (f"Q offset +{args.q_offset:g}", offset_q(init, args.q_offset))):
        ref_loss, ref_grad = one_update_grads(agent, batch, "fp32")
        _, other_grad = one_update_grads(agent, other, "fp32")
        res = {"fp32": ref_loss, "minibatch": {g: rel(ref_grad[g], other_grad[g]) for g in GROUPS}}
        lines += [f"### {name}", "", "| term | fp32 | bf16 encoder: rel. error | bf16 autocast: rel. error |",
                  "|---|---:|---:|---:|"]
        cmp = {}
        for setting in ("bf16 encoder", "bf16 autocast"):
            loss, grad = one_update_grads(agent, batch, setting)
            cmp[setting] = {
                "loss_rel": {k: abs(loss[k] - ref_loss[k]) / max(abs(ref_loss[k]), 1e-12) for k in LOSSES},
                "grad_rel": {g: rel(ref_grad[g], grad[g]) for g in GROUPS},
                "grad_cos": {g: cos(ref_grad[g], grad[g]) for g in GROUPS},
            }
        res.update(cmp)
        results[name] = res
        enc, full = cmp["bf16 encoder"], cmp["bf16 autocast"]
        lines += [f"| {k} | {ref_loss[k]:.5g} | {enc['loss_rel'][k]:.1e} | {full['loss_rel'][k]:.1e} |"
                  for k in LOSSES]
        lines += ["", ("| gradient of | bf16 encoder: rel. error (cos) | bf16 autocast: rel. error (cos) | "
                       "fp32, another minibatch: rel. difference |"), "|---|---:|---:|---:|"]
        lines += [f"| {g} | {enc['grad_rel'][g]:.1e} ({enc['grad_cos'][g]:.5f}) | "
                  f"{full['grad_rel'][g]:.1e} ({full['grad_cos'][g]:.5f}) | {res['minibatch'][g]:.1e} |"
                  for g in GROUPS]
        lines.append("")
    cmd = bench_command()
    head = [f"Command: `{cmd}`", "",
            (f"torch {torch.__version__}, batch {args.batch} of cartpole-swingup frames (random policy), "
             "augmented view a random shift; one PQDA update's loss terms and gradients (critic + PAQC + actor + "
             "alpha, nothing stepped) against fp32 on the same weights and batch. Relative error "
             "|x - x_fp32| / |x_fp32| (for gradients, of the whole group's vector)."), ""]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "precision_numerics.md").write_text("\n".join(head + lines))
    (out / "precision_numerics.json").write_text(json.dumps({"command": cmd, "results": results}, indent=2))
    print("\n".join(head + lines))


if __name__ == "__main__":
    main()
