"""The run layer of the recipe (``recipes/pqda_sac.py``): what a training run needs around the components.

- :mod:`~torchrl_pqda.runner.factories`: env, buffer, sampling transforms and agent from a config.
- :mod:`~torchrl_pqda.runner.config_checks`: a config checked before anything is built (fields, data, disk).
- :mod:`~torchrl_pqda.runner.counters`: the loop's typed counters (frames, updates, evaluations).
- :mod:`~torchrl_pqda.runner.checkpoint`: save and resume a run exactly; load a trained policy.
- :mod:`~torchrl_pqda.runner.run_dir`: one run per directory (its lock), preemption and requeue signals.
- :mod:`~torchrl_pqda.runner.run_logs`: what runs leave on disk (eval curves, configs, episode files), read back.
- :mod:`~torchrl_pqda.runner.reporting`: loggers, metric averages and evaluation videos.
- :mod:`~torchrl_pqda.runner.divergence`: stop a diverging run, naming the loss term or action and the update.
- :mod:`~torchrl_pqda.runner.sweep`: a job of a hydra sweep: its share of the cores, its own run dir.
- :mod:`~torchrl_pqda.runner.code_version`: the commit a result was made with.

Each module is imported on its own (``from torchrl_pqda.runner.checkpoint import load_policy``).
"""
