"""What each of DMControl-GB's SAC details costs in one update, as ratios against the agent without it.

The details that change the update's work (``agent.actor_projection="own"``: the actor's own projection of the
conv trunk; ``agent.next_action="online"``: the TD target's next action from one more online-encoder pass on
the next frames; ``agent.critic_first``: the actor loss computed again after the critic's step) are timed one
at a time, and all together, against the agent without them (``base``, DMC-GB's free details kept), one
``PixelSAC.update`` (PQDA's consistency term, an augmented view) per variant per round, round-robin. At 4 conv
layers / 50-d features (the cpu budget) and 11 / 100 (the paper budget). Writes ``<out>.md`` and ``<out>.json``.

    python -m bench.sac_details --threads 1 [--batch 128] [--rounds 5] [--out results/bench]
"""

from __future__ import annotations

import argparse

import torch
from torchrl.data import Bounded

from bench._timing import add_output, bench_command, output_stem, time_round_robin, write_results
from bench.update_speed import fake_batch
from torchrl_pqda.agents import PixelSAC, SACConfig

BASE = {"actor_projection": "shared", "next_action": "target", "critic_first": False}
VARIANTS = {
    "base": {},
    "actor_projection=own": {"actor_projection": "own"},
    "next_action=online": {"next_action": "online"},
    "critic_first": {"critic_first": True},
    "all three (DMC-GB)": {"actor_projection": "own", "next_action": "online", "critic_first": True},
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=128)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--threads", type=int, default=1)
    add_output(parser, "results/bench", "sac_details")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    command = bench_command()
    spec = Bounded(-1, 1, shape=(6,))
    data = fake_batch(args.batch, spec, torch.device("cpu"))
    rows = []
    for layers, dim in ((4, 50), (11, 100)):
        def update_fn(overrides, layers=layers, dim=dim):
            agent = PixelSAC(spec, 9, 84, SACConfig(encoder_layers=layers, feature_dim=dim, consistency="paqc",
                                                   actor_update_freq=1, **{**BASE, **overrides}))
            return lambda: agent.update(data.clone())  # the actor steps every update: critic_first always acts
        times = time_round_robin({name: update_fn(o) for name, o in VARIANTS.items()}, rounds=args.rounds)
        rows += [{"encoder": f"{layers} layers, {dim}-d", "variant": name, "seconds": t,
                  "ratio_to_base": t / times["base"]} for name, t in times.items()]
    result = {"command": command, "threads": torch.get_num_threads(),
              "batch": args.batch, "rounds": args.rounds, "rows": rows}
    lines = [
        f"`{command}`",
        "",
        (f"One `PixelSAC.update` (PAQC, augmented view, actor stepped every update), batch {args.batch}, fp32, "
         f"torch {torch.__version__}, {torch.get_num_threads()} thread(s), medians of {args.rounds} round-robin "
         "rounds. `base`: DMC-GB's free details (init, log-std squash, /255, no last ReLU) without the three "
         "timed ones. Shared machine: read the ratios."),
        "",
        "| encoder | variant | s / update | x base |",
        "|---|---|---:|---:|",
        *(f"| {r['encoder']} | {r['variant']} | {r['seconds']:.3f} | {r['ratio_to_base']:.3f} |" for r in rows),
    ]
    write_results(output_stem(args), result, lines)


if __name__ == "__main__":
    main()
