"""Update time of pixel SAC compositions and presets, as ratios measured in the same run.

1. ``naive``: the encoder inside the actor and the Q network given to a plain ``SACLoss`` (it then runs per Q
   copy, for the actor, and for the target) vs ``sac``: ours, the encoder once per batch outside the loss.
2. ``sac``, ``svea``, ``pqda`` updates (batches already augmented: augmentation is timed in
   ``bench/augment_speed.py``), with the least extra work PQDA needs over SAC as a bound: one more encoder
   forward+backward on the augmented batch, plus the Q heads on it.
3. End to end (collection with masks, buffer, augmentation, updates) over a short window, per 10k frames.

Variants are timed round-robin (one update of each per round) so that load drift hits them alike.

    python bench/update_speed.py [--batch 128] [--rounds 5] [--e2e-steps 64] [--out results/bench]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import torch
from _timing import env_prefix, time_round_robin  # bench/_timing.py, beside this script
from tensordict import TensorDict
from tensordict.nn import ProbabilisticTensorDictSequential, TensorDictModule, TensorDictSequential

from torchrl_pqda.envs import make_env
from torchrl_pqda.modules import PixelEncoder, PixelSAC, SACConfig, make_actor, make_qvalue
from torchrl_pqda.objectives import PixelSACLoss


def fake_batch(n: int, spec) -> TensorDict:
    pix = lambda: torch.randint(0, 256, (n, 9, 84, 84), dtype=torch.uint8)
    nxt = TensorDict(pixels=pix(), reward=torch.rand(n, 1), done=torch.zeros(n, 1, dtype=torch.bool),
                     terminated=torch.zeros(n, 1, dtype=torch.bool), batch_size=[n])
    return TensorDict(pixels=pix(), pixels_aug=pix(), action=spec.rand((n,)), next=nxt, batch_size=[n])


def naive_update(spec):
    """Encoder inside the networks, plain SACLoss: what composing TorchRL's pieces directly gives."""
    def encoder():
        return TensorDictModule(PixelEncoder(9, 84), in_keys=["pixels"], out_keys=["feature"])

    heads = make_actor(spec).module  # [loc/scale net, TanhNormal]
    actor = ProbabilisticTensorDictSequential(encoder(), *heads)
    qvalue = TensorDictSequential(encoder(), make_qvalue(spec))
    loss = PixelSACLoss(actor, qvalue, loss_function="l2", alpha_init=0.1, action_spec=spec)
    loss.make_value_estimator(gamma=0.99)
    optim = torch.optim.Adam(loss.parameters(), lr=1e-3)

    def step(batch):
        out = loss(batch.exclude("pixels_aug"))
        total = out["loss_qvalue"] + out["loss_actor"] + out["loss_alpha"]
        optim.zero_grad()
        total.backward()
        optim.step()
    return step


def agent_update(spec, consistency, views):
    agent = PixelSAC(spec, 9, 84, SACConfig(consistency=consistency, views=views))
    keep = list(views)

    def step(batch):
        agent.update(batch.select(*keep, "action", "next"))
    return step, agent


def bound_parts(agent, batch):
    """Encoder forward+backward on one batch, and the twin Q heads forward+backward on it."""
    enc, q = agent.encoder.module, agent.loss

    def enc_fb():
        enc(batch["pixels_aug"]).sum().backward()

    def heads_fb():
        feat = torch.randn(batch.shape[0], 50, requires_grad=True)
        td = TensorDict(feature=feat, action=batch["action"], batch_size=batch.shape)
        q._vmap_qnetworkN0(td, q.qvalue_network_params)["state_action_value"].sum().backward()
    return enc_fb, heads_fb


def end_to_end(algo: str, steps: int) -> float:
    """Seconds per agent step of the recipe's loop (collect + mask + store + sample/augment + update)."""
    from hydra import compose, initialize_config_dir
    from torchrl.collectors import Collector

    from torchrl_pqda.data.replay import select_stored
    from torchrl_pqda.factories import make_agent, make_buffer, make_train_env

    root = Path(__file__).resolve().parents[1]
    with initialize_config_dir(str(root / "configs"), version_base="1.3"):
        cfg = compose("config", overrides=[f"algo={algo}", "buffer.prefetch=0"])
    env = make_train_env(cfg)
    agent = make_agent(cfg, env)
    buffer = make_buffer(cfg)
    warm = cfg.buffer.batch_size
    collector = Collector(env, agent.policy, frames_per_batch=1, total_frames=warm + steps,
                          init_random_frames=warm, auto_register_policy_transforms=False)
    t0 = None
    for i, batch in enumerate(collector):
        buffer.extend(select_stored(batch))
        if i + 1 == warm:
            t0 = time.perf_counter()
        elif i + 1 > warm:
            agent.update(buffer.sample())
    collector.shutdown()
    return (time.perf_counter() - t0) / steps


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--batch", type=int, default=128)
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--e2e-steps", type=int, default=64, help="agent steps timed end to end per preset (0: skip)")
    p.add_argument("--out", default="results/bench")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    args = p.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    spec = make_env("cartpole-swingup", render_quality="fast").action_spec
    batch = fake_batch(args.batch, spec)
    sac, sac_agent = agent_update(spec, "none", {"pixels": "feature"})
    svea, _ = agent_update(spec, "svea", {"pixels": "feature", "pixels_aug": "feature_aug"})
    pqda, _ = agent_update(spec, "paqc", {"pixels": "feature", "pixels_aug": "feature_aug"})
    enc_fb, heads_fb = bound_parts(sac_agent, batch)
    fns = {"naive": naive_update(spec), "sac": sac, "svea": svea, "pqda": pqda, "encoder_fb": enc_fb,
           "heads_fb": heads_fb}
    t = time_round_robin({k: (lambda f=f: f(batch.clone())) if k in ("naive", "sac", "svea", "pqda") else f
                          for k, f in fns.items()}, args.rounds)
    bound = (t["sac"] + t["encoder_fb"] + t["heads_fb"]) / t["sac"]
    rows = {
        "naive / sac (encoder inside the Q copies vs once per batch)": t["naive"] / t["sac"],
        "svea / sac": t["svea"] / t["sac"],
        "pqda / sac": t["pqda"] / t["sac"],
        "bound: (sac + encoder fwd+bwd + heads fwd+bwd) / sac": bound,
        "pqda / bound": t["pqda"] / t["sac"] / bound,
    }
    e2e = {}
    if args.e2e_steps:
        for algo in ("sac", "svea", "pqda"):
            e2e[algo] = end_to_end(algo, args.e2e_steps)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cmd = env_prefix() + "python " + " ".join(sys.argv)
    lines = [f"Command: `{cmd}`", "",
             (f"torch {torch.__version__}, {torch.get_num_threads()} threads, batch {args.batch}, median of "
             f"{args.rounds} round-robin rounds. Absolute times depend on machine load; the ratios are the result."),
             "", "| update | seconds |", "|---|---:|"]
    lines += [f"| {k} | {v:.3f} |" for k, v in t.items()]
    lines += ["", "| ratio | value |", "|---|---:|"] + [f"| {k} | {v:.2f} |" for k, v in rows.items()]
    if e2e:
        lines += ["", (f"End to end (cartpole-swingup, the recipe's default budget: fast rendering, masks, buffer, "
                  f"augmentation, one update per agent step; {args.e2e_steps} steps timed after a warm-up):"), "",
                  "| preset | s / agent step | s / 10k frames | / sac |", "|---|---:|---:|---:|"]
        lines += [f"| {a} | {s:.3f} | {s * 10_000 / 8:.0f} | {s / e2e['sac']:.2f} |" for a, s in e2e.items()]
    (out / "update_speed.md").write_text("\n".join(lines) + "\n")
    (out / "update_speed.json").write_text(json.dumps({"command": cmd, "seconds": t, "ratios": rows,
                                                       "end_to_end_s_per_step": e2e}, indent=2))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
