"""Update cost of the compared methods' presets against SAC's, SAC batch 128, in one run (Table 6 / Fig. 4's axis).

Every preset is built as the recipe builds it (``make_train_env``, ``make_agent``, ``make_buffer`` on
``configs/``: the recipe's default encoder precision unless ``--precision``, fast rendering), its buffer filled with the same random-action transitions (collected once,
with GMM masks for the presets that store them). Timed round-robin, one call of each per round:

- ``update``: two agent updates on one batch sampled (and augmented) once from the preset's buffer, halved: the
  methods' auxiliary terms run every other update, so a pair is one period of every preset's schedule;
- ``sample``: one ``buffer.sample()``: the stored frames gathered and the preset's sampling-time augmentations
  (SODA samples 256 rows, the others 128).

The paper's column is its Table 6 / Fig. 4 wall time of a whole run (GPU, collection and evaluation included)
over SAC's 5.5 h, where it gives one; it is context, not the same measure.

    python bench/method_cost.py --threads 1 [--rounds 3] [--steps 256] [--presets sac drq ...] [--out ...]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import torch
from _timing import env_prefix, time_round_robin, write_results  # bench/_timing.py, beside this script
from hydra import compose, initialize_config_dir

from torchrl_pqda.data.replay import select_stored
from torchrl_pqda.factories import make_agent, make_buffer, make_train_env

ROOT = Path(__file__).resolve().parents[1]
PRESETS = ("sac", "drq", "svea", "pqda", "srm", "soda", "sgqn", "sgqn_paqc", "sgqn_gmm")
#: whole-run wall time over SAC's 5.5 h in the paper (Fig. 4, Table 6; DESIGN.md), where it gives one
PAPER = {"sac": 1.0, "pqda": 6.5 / 5.5, "sgqn": 13 / 5.5, "sgqn_gmm": 10.5 / 5.5, "smg": 17 / 5.5,
         "smg_gmm": 13.5 / 5.5}


def config(preset: str, batch: int, pool: int, steps: int, precision: str | None):
    overrides = [f"algo={preset}", f"budget.batch_size={batch}", "budget.render_quality=fast", "buffer.prefetch=0",
                 f"augment.pool_size={pool}", f"buffer.capacity={steps}"]
    overrides += [] if precision is None else [f"precision={precision}"]
    with initialize_config_dir(str(ROOT / "configs"), version_base="1.3"):
        return compose("config", overrides=overrides)


def macs(module: torch.nn.Module, *inputs) -> int:
    """Multiply-accumulates of one forward of ``module``'s convolutions and linear layers, counted by hooks."""
    total = 0

    def count(m, _inputs, out):
        nonlocal total
        if isinstance(m, torch.nn.Conv2d):
            total += out.numel() * (m.in_channels // m.groups) * m.kernel_size[0] * m.kernel_size[1]
        elif isinstance(m, torch.nn.Linear):
            total += out.numel() * m.in_features

    hooks = [m.register_forward_hook(count) for m in module.modules() if isinstance(m, (torch.nn.Conv2d, torch.nn.Linear))]
    with torch.no_grad():
        module(*inputs)
    for h in hooks:
        h.remove()
    return total


def transitions(cfg, steps: int):
    """``steps`` random-action transitions of the preset's training env (with its masks), as stored."""
    env = make_train_env(cfg)
    data = select_stored(env.rollout(steps, break_when_any_done=False))
    env.close()
    return data


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--batch", type=int, default=128, help="the SAC batch (budget.batch_size)")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--steps", type=int, default=256, help="transitions in each preset's buffer")
    p.add_argument("--pool", type=int, default=64, help="background images decoded for the overlays")
    p.add_argument("--presets", nargs="+", default=list(PRESETS))
    p.add_argument("--precision", choices=["fp32", "bf16", "auto"], default=None,
                   help="encoder precision (default: the config's)")
    p.add_argument("--out", default="results/bench/method_cost")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    args = p.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    if "sac" not in args.presets:
        raise SystemExit("--presets must include sac, the baseline of every ratio")
    torch.manual_seed(0)
    cfgs = {name: config(name, args.batch, args.pool, args.steps, args.precision) for name in args.presets}
    stored = {}  # one collection per mask kind, shared by the presets that store that mask
    fns, shapes, flops = {}, {}, {}
    for name, cfg in cfgs.items():
        if cfg.mask.kind not in stored:
            stored[cfg.mask.kind] = transitions(cfg, args.steps)
        agent, buffer = make_agent(cfg, make_train_env(cfg)), make_buffer(cfg)
        buffer.extend(stored[cfg.mask.kind])
        batch = buffer.sample()
        encoder = agent.encoder.module
        setting = f"{encoder.compute_dtype(batch['pixels'].device)}".removeprefix("torch.") + (
            ", channels-last" if encoder.channels_last else "")
        shapes[name] = {"buffer_batch": batch.shape[0], "sac_rows": agent.config.batch_size or batch.shape[0],
                        "auxiliaries": sorted(agent.auxiliaries), "update_views": sorted(agent.update_views)}
        fns[f"{name} update"] = lambda a=agent, b=batch: [a.update(b.clone()) for _ in range(2)]
        if name == "sac" or "sgqn" in agent.auxiliaries:  # what a batch costs the encoder and SGQN's decoder
            rows = batch[: args.batch]
            flops.setdefault("encoder", macs(agent.encoder.module, rows["pixels"]))
            if "sgqn" in agent.auxiliaries:
                feature = torch.zeros(args.batch, agent.encoder.module.feature_dim)
                flops.setdefault("sgqn_decoder", macs(agent.auxiliaries["sgqn"].loss.decoder, feature, rows["action"]))
        fns[f"{name} sample"] = buffer.sample
    load = {"before": os.getloadavg()}
    t = time_round_robin(fns, args.rounds)
    load["after"] = os.getloadavg()
    upd = {name: t[f"{name} update"] / 2 for name in cfgs}
    smp = {name: t[f"{name} sample"] for name in cfgs}
    rows = {name: {"update_s": upd[name], "sample_s": smp[name], "update_vs_sac": upd[name] / upd["sac"],
                   "sample_plus_update_vs_sac": (upd[name] + smp[name]) / (upd["sac"] + smp["sac"]),
                   "paper_run_time_vs_sac": PAPER.get(name), **shapes[name]} for name in cfgs}
    cmd = env_prefix() + "python " + " ".join(sys.argv)
    fmt_load = "; ".join(f"{k} {' '.join(f'{x:.1f}' for x in v)}" for k, v in load.items())
    lines = [f"Command: `{cmd}`", "",
             (f"torch {torch.__version__}, {torch.get_num_threads()} threads, encoder {setting} (precision "
              f"{cfgs['sac'].precision}), SAC batch {args.batch}, median of "
              f"{args.rounds} round-robin rounds; per update = half of two consecutive updates (the methods' "
              "terms run every other one). Absolute times depend on the machine's load (shared here); the ratios "
              "are the result."), "",
             f"Load average (1, 5, 15 min; {os.cpu_count()} cores): {fmt_load}.", "",
             "| preset | s / update | update / sac | s / sample | (sample + update) / sac | paper run time / sac |",
             "|---|---:|---:|---:|---:|---:|"]
    for name, r in rows.items():
        paper = "" if r["paper_run_time_vs_sac"] is None else f"{r['paper_run_time_vs_sac']:.2f}"
        lines.append(f"| {name} | {r['update_s']:.3f} | {r['update_vs_sac']:.2f} | {r['sample_s']:.3f} | "
                     f"{r['sample_plus_update_vs_sac']:.2f} | {paper} |")
    lines += ["", "What each update runs (rows of the sampled batch; terms and views composed into the agent):", "",
              "| preset | buffer batch | SAC rows | auxiliary terms | views in the update |", "|---|---:|---:|---|---|"]
    lines += [f"| {n} | {r['buffer_batch']} | {r['sac_rows']} | {', '.join(r['auxiliaries']) or '-'} | "
              f"{', '.join(r['update_views']) or '-'} |" for n, r in rows.items()]
    lines += ["", ("drq and srm run SAC's update (their augmentations happen at sampling), so the spread of their "
                   "update / sac around 1 is this run's timing noise.")]
    if "sgqn_decoder" in flops:
        lines += ["", (f"One forward on {args.batch} rows, counted by hooks on the conv and linear layers: the encoder "
                       f"{flops['encoder'] / 1e9:.1f} GMAC, SGQN's attribution decoder (SGQN's architecture, fp32: the "
                       f"precision setting covers the encoder only) {flops['sgqn_decoder'] / 1e9:.1f} GMAC; it runs "
                       "every other update, forward and backward, beside the attribution (a guided-backprop pass "
                       "through encoder and Q head) and the masked view's encoder pass.")]
    write_results(args.out, {"command": cmd, "load_average": load, "seconds": t, "presets": rows, "macs": flops}, lines)


if __name__ == "__main__":
    main()
