"""Benchmarks and numerical studies, not tests: run each from the repository root as ``python -m bench.<name>``.

Speed benches print ratios against a baseline measured in the same run and write ``results/bench/<name>.md``
and ``.json`` (the JSON records the versions and the command that made it). The studies (``mask_quality``,
``mask_params``, ``mask_misses``, ``gt_mask_fraction``, ``invariance_probe``, ``rliable_agreement``) write
beside the results of their topic (``results/masks/``, ``results/methods/``, ``results/probe/``,
``results/aggregate/``). ``bench/gpu_check.sh`` runs the GPU checks on a CUDA machine.
"""
