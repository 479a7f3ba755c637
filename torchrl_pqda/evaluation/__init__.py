"""Evaluation: episodes over the benchmark looks, where each look's sources come from, the invariance probe,
and the aggregate statistics of a study.

- :mod:`~torchrl_pqda.evaluation.episodes`: :func:`evaluate` a policy over looks, :func:`summarise` and write
  the tables (DMC-GB's protocol).
- :mod:`~torchrl_pqda.evaluation.sources`: the colour sets and clip folders each look shows, and the check that
  training never saw them.
- :mod:`~torchrl_pqda.evaluation.probe`: :class:`InvarianceProbe`, the encoder's feature distance between paired
  renders of the same states.
- :mod:`~torchrl_pqda.evaluation.aggregate`: IQM with stratified-bootstrap intervals (rliable's definitions).
- :mod:`~torchrl_pqda.evaluation.mask_quality`: a mask against the renderer's ground truth.
"""

from torchrl_pqda.evaluation.episodes import (
    RECORD_FIELDS,
    TEST_SEED_OFFSET,
    bar_chart,
    evaluate,
    markdown_table,
    mode_env_factory,
    summarise,
    write_csv,
)
from torchrl_pqda.evaluation.probe import InvarianceProbe, make_probe
from torchrl_pqda.evaluation.sources import EvalSources, check_disjoint

__all__ = [
    "RECORD_FIELDS",
    "TEST_SEED_OFFSET",
    "EvalSources",
    "InvarianceProbe",
    "bar_chart",
    "check_disjoint",
    "evaluate",
    "make_probe",
    "markdown_table",
    "mode_env_factory",
    "summarise",
    "write_csv",
]
