"""Update cost of the compared methods' presets against SAC's and PQDA's, SAC batch 128, in one run (Table 6 / Fig. 4).

Every preset is built as the recipe builds it (``make_train_env``, ``make_agent``, ``make_buffer`` on ``configs/``)
at ``--budget`` (default ``paper``: DMC-GB's 11-layer encoder, 100-d features and SAC details, the architecture
the paper's timings ran), the recipe's default encoder precision unless ``--precision``, fast rendering; its buffer
is filled with the same random-action transitions (collected once, with GMM masks for the presets that store
them). Timed round-robin, one call of each per round:

- ``update``: two agent updates on one batch sampled (and augmented) once from the preset's buffer, halved: the
  methods' auxiliary terms run every other update, so a pair is one period of every preset's schedule;
- ``sample``: one ``buffer.sample()``: the stored frames gathered and the preset's sampling-time augmentations
  (SODA samples 256 rows, the others 128).

Before timing, one update pair per preset is run with forward hooks that count the passes of the encoder and of
the methods' decoders (what makes a preset slow). The paper's columns are its Table 6 / Fig. 4 wall time of a whole
run (GPU, collection and evaluation included) over SAC's 5.5 h and PQDA's 6.5 h, where it gives one; they are
context, not the same measure.

    python -m bench.method_cost --threads 1 [--budget paper] [--rounds 3] [--steps 256] [--presets sac pqda ...]
"""

from __future__ import annotations

import argparse
import os

import torch

from bench._timing import add_output, bench_command, output_stem, time_round_robin, write_results
from torchrl_pqda.data.replay import select_stored
from torchrl_pqda.objectives.sgqn import SGQNAttributionLoss
from torchrl_pqda.runner.config import compose
from torchrl_pqda.runner.factories import make_agent, make_buffer, make_train_env

PRESETS = ("sac", "drq", "svea", "pqda", "srm", "soda", "sgqn", "sgqn_paqc", "sgqn_gmm", "smg", "smg_paqc", "smg_gmm")
BASELINES = ("sac", "pqda")  # every ratio is against these, measured in the same run
#: whole-run wall time in hours in the paper (Fig. 4's text: SAC 5.5, PQDA 6.5; Table 6: SGQN, SMG and w/ GMM-Mask)
PAPER_HOURS = {"sac": 5.5, "pqda": 6.5, "sgqn": 13, "sgqn_gmm": 10.5, "smg": 17, "smg_gmm": 13.5}


def config(preset: str, budget: str, batch: int, pool: int, steps: int, precision: str | None):
    overrides = [f"algo={preset}", f"budget={budget}", f"agent.batch_size={batch}", "env.render_quality=fast", "buffer.prefetch=0",
                 f"augment.pool_size={pool}", f"buffer.capacity={steps}",
                 f"collect.frames={8 * (steps + 8)}"]  # cartpole's repeat 8: room for the bench's rows on any budget
    overrides += [] if precision is None else [f"precision={precision}"]
    return compose(*overrides)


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


def sgqn_decoder(agent) -> torch.nn.Module:
    """SGQN's attribution decoder, inside its auxiliary term (wrapped with its post-step target when separate)."""
    return next(m.decoder for m in agent.auxiliaries["sgqn"].modules() if isinstance(m, SGQNAttributionLoss))


def passes(agent, batch) -> dict[str, int]:
    """Forward calls of the encoder's conv trunk (the online modules: SODA's target branch too, whose parameters
    it swaps in) and of each method's networks during one update pair on ``batch`` (hooks)."""
    watched = {"conv trunk": agent.encoder.module.convs}
    if "sgqn" in agent.auxiliaries:
        watched["sgqn decoder"] = sgqn_decoder(agent)
    if "smg" in agent.auxiliaries:
        model = agent.auxiliaries["smg"].loss.model
        watched |= {"smg background encoder": model.back_encoder, "smg foreground decoder": model.fore_decoder,
                    "smg background decoder": model.back_decoder}
    counts = dict.fromkeys(watched, 0)
    hooks = [m.register_forward_hook(lambda *_, n=name: counts.__setitem__(n, counts[n] + 1))
             for name, m in watched.items()]
    for _ in range(2):
        agent.update(batch.clone())
    for h in hooks:
        h.remove()
    return counts


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--budget", default="paper", help="configs/budget/ (paper: DMC-GB's 11-layer encoder and SAC)")
    p.add_argument("--batch", type=int, default=128, help="the SAC batch (agent.batch_size)")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--steps", type=int, default=256, help="transitions in each preset's buffer")
    p.add_argument("--pool", type=int, default=64, help="background images decoded for the overlays")
    p.add_argument("--presets", nargs="+", default=list(PRESETS))
    p.add_argument("--precision", choices=["fp32", "bf16", "auto"], default=None,
                   help="encoder precision (default: the config's)")
    add_output(p, "results/bench", "method_cost")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    args = p.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    if not set(BASELINES) <= set(args.presets):
        raise SystemExit(f"--presets must include {' and '.join(BASELINES)}, the baselines of every ratio")
    torch.manual_seed(0)
    cfgs = {name: config(name, args.budget, args.batch, args.pool, args.steps, args.precision) for name in args.presets}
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
                        "auxiliaries": sorted(agent.auxiliaries), "update_views": sorted(agent.update_views),
                        "passes_per_2_updates": passes(agent, batch)}
        fns[f"{name} update"] = lambda a=agent, b=batch: [a.update(b.clone()) for _ in range(2)]
        rows = batch[: args.batch]
        flops.setdefault("encoder", macs(encoder, rows["pixels"]))  # what a batch costs the encoder and decoders
        if "sgqn" in agent.auxiliaries:
            feature = torch.zeros(args.batch, encoder.feature_dim)
            flops.setdefault("sgqn_decoder", macs(sgqn_decoder(agent), feature, rows["action"]))
        if "smg" in agent.auxiliaries:  # SMG's decoders decode every frame of a stack, one feature each
            model = agent.auxiliaries["smg"].loss.model
            feature = torch.zeros(args.batch * model.frames, encoder.feature_dim)
            flops.setdefault("smg_decoder", macs(model.back_decoder, feature))
            flops.setdefault("smg_frames", model.frames)
        fns[f"{name} sample"] = buffer.sample
    load = {"before": os.getloadavg()}
    t = time_round_robin(fns, args.rounds, warmup=0)  # passes() ran each preset's first update pair
    load["after"] = os.getloadavg()
    upd = {name: t[f"{name} update"] / 2 for name in cfgs}
    smp = {name: t[f"{name} sample"] for name in cfgs}
    rows = {}
    for name in cfgs:
        hours = PAPER_HOURS.get(name)
        rows[name] = {"update_s": upd[name], "sample_s": smp[name], **{
            f"{k}_vs_{b}": v for b in BASELINES for k, v in (
                ("update", upd[name] / upd[b]), ("sample_plus_update", (upd[name] + smp[name]) / (upd[b] + smp[b])),
                ("paper_run_time", None if hours is None else hours / PAPER_HOURS[b]))}, **shapes[name]}
    cmd = bench_command()
    fmt_load = "; ".join(f"{k} {' '.join(f'{x:.1f}' for x in v)}" for k, v in load.items())

    def ratio(x):
        return "" if x is None else f"{x:.2f}"

    lines = [f"Command: `{cmd}`", "",
             (f"torch {torch.__version__}, {torch.get_num_threads()} threads, budget {args.budget} "
              f"({cfgs['sac'].agent.encoder_layers} conv layers, {cfgs['sac'].agent.feature_dim}-d features, "
              f"critic_first={cfgs['sac'].agent.critic_first}), encoder {setting} (precision "
              f"{cfgs['sac'].precision}), SAC batch {args.batch}, median of "
              f"{args.rounds} round-robin rounds; per update = half of two consecutive updates (the methods' "
              "terms run every other one). Absolute times depend on the machine's load (shared here); the ratios "
              "are the result."), "",
             f"Load average (1, 5, 15 min; {os.cpu_count()} cores): {fmt_load}.", "",
             ("| preset | s / update | update / sac | update / pqda | s / sample | (sample + update) / sac "
             "| (sample + update) / pqda | paper run time / sac | paper run time / pqda |"),
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for name, r in rows.items():
        lines.append(f"| {name} | {r['update_s']:.3f} | {ratio(r['update_vs_sac'])} | {ratio(r['update_vs_pqda'])} "
                     f"| {r['sample_s']:.3f} | {ratio(r['sample_plus_update_vs_sac'])} "
                     f"| {ratio(r['sample_plus_update_vs_pqda'])} | {ratio(r['paper_run_time_vs_sac'])} "
                     f"| {ratio(r['paper_run_time_vs_pqda'])} |")
    lines += ["", ("What each update runs (rows of the sampled batch; terms and views composed into the agent; forward "
              "passes counted by hooks over one pair of updates):"), "",
              "| preset | buffer batch | SAC rows | auxiliary terms | views in the update | passes per 2 updates |",
              "|---|---:|---:|---|---|---|"]
    lines += [f"| {n} | {r['buffer_batch']} | {r['sac_rows']} | {', '.join(r['auxiliaries']) or '-'} | "
              f"{', '.join(r['update_views']) or '-'} | "
              f"{', '.join(f'{k} {v}' for k, v in r['passes_per_2_updates'].items())} |" for n, r in rows.items()]
    lines += ["", ("drq and srm run SAC's update (their augmentations happen at sampling), so the spread of their "
                   "update / sac around 1 is this run's timing noise.")]
    gmac = {k: v / 1e9 for k, v in flops.items() if k != "smg_frames"}
    parts = [f"the encoder {gmac['encoder']:.1f} GMAC"]
    if "sgqn_decoder" in gmac:
        parts.append(f"SGQN's attribution decoder {gmac['sgqn_decoder']:.1f} GMAC")
    if "smg_decoder" in gmac:
        parts.append(f"one of SMG's frame decoders {gmac['smg_decoder']:.1f} GMAC (it decodes each of a stack's "
                     f"{flops['smg_frames']} frames)")
    lines += ["", (f"One forward on {args.batch} rows, counted by hooks on the conv and linear layers: "
                   f"{', '.join(parts)} (the decoders run in fp32: the precision setting covers the encoder only).")]
    write_results(output_stem(args), {"command": cmd, "load_average": load, "seconds": t, "presets": rows, "macs": flops}, lines)


if __name__ == "__main__":
    main()
