"""Our IQM and stratified-bootstrap interval against rliable's, on the same score matrices.

rliable (google-research/rliable) is not a dependency: it pulls arch, statsmodels, pandas and seaborn, and its
arch 7.2 fails to import with pandas 3. Run this with a Python that has rliable (and numpy), for example a
throwaway venv, from the repository root:

    python3 -m venv /tmp/rly-venv && /tmp/rly-venv/bin/pip install rliable "pandas<3"
    /tmp/rly-venv/bin/python -m bench.rliable_agreement --out results/aggregate

``torchrl_pqda/evaluation/aggregate.py`` is loaded from its file (it needs numpy only), so that venv needs no torch.
The point estimates must agree exactly; the intervals differ by Monte Carlo error only (both 50000 replicates,
different random streams). ``tests/evaluation/test_aggregate.py`` checks our intervals against the numbers written here.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
from pathlib import Path

import numpy as np
import rliable.library as rly
from rliable import metrics

from bench._timing import add_output, bench_command, output_stem

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("aggregate", ROOT / "torchrl_pqda" / "evaluation" / "aggregate.py")
aggregate = importlib.util.module_from_spec(spec)
spec.loader.exec_module(aggregate)


def cases() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(1234)
    return {
        # rliable's own tests (tests/library_test.py, tests/rliable/metrics_test.py)
        "library_test_x_5x16": np.arange(80.0).reshape(5, 16),
        "metrics_test_x_4x2": np.array([[1.0, 2.0], [2.0, 2.0], [1.0, 1.0], [2.0, 1.0]]),
        "metrics_test_y_3x2": np.array([[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]]),
        # DMC-like returns: 5 seeds x 3 tasks, 3 seeds x 1 task, 10 seeds x 5 tasks with an outlier run
        "returns_5x3": np.round(rng.normal([600.0, 350.0, 800.0], [80.0, 120.0, 40.0], size=(5, 3)), 1),
        "returns_3x1": np.array([[210.0], [250.0], [180.0]]),
        "returns_10x5_outlier": np.round(np.concatenate(
            [rng.normal(500.0, 100.0, size=(9, 5)), [[20.0, 900.0, 15.0, 990.0, 30.0]]]), 1),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--reps", type=int, default=50_000)
    add_output(p, "results/aggregate", "rliable_agreement")
    args = p.parse_args()
    out = {"command": bench_command(), "reps": args.reps, "cases": {}}
    for name, scores in cases().items():
        def func(x):
            return np.array([metrics.aggregate_iqm(x)])

        np.random.seed(0)  # rliable's StratifiedBootstrap draws its indices from numpy's global RNG
        point, interval = rly.get_interval_estimates({name: scores}, func, reps=args.reps)
        ours_lo, ours_hi = aggregate.stratified_bootstrap_ci(scores, reps=args.reps, seed=0)
        out["cases"][name] = {
            "scores": scores.tolist(),
            "rliable": {"iqm": float(point[name][0]), "ci": [float(interval[name][0, 0]),
                                                              float(interval[name][1, 0])]},
            "ours": {"iqm": aggregate.iqm(scores), "ci": [ours_lo, ours_hi]},
        }
        r, o = out["cases"][name]["rliable"], out["cases"][name]["ours"]
        print(f"{name:24s} iqm rliable {r['iqm']:9.3f} ours {o['iqm']:9.3f}   "
              f"ci rliable [{r['ci'][0]:8.3f}, {r['ci'][1]:8.3f}] ours [{o['ci'][0]:8.3f}, {o['ci'][1]:8.3f}]")
    path = output_stem(args).with_suffix(".json")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
