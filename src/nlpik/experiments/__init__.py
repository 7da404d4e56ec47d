"""Experiments: a TOML config expanded into cases, run on an executor, stored as Parquet.

- :mod:`~nlpik.experiments.config` — :func:`load_config` (validation with key paths, ``--set``
  overrides)
- :mod:`~nlpik.experiments.cases` — :func:`expand`: figure × goal set × target × start × solver ×
  repetition
- :mod:`~nlpik.experiments.worker` — one case: build its problem once per worker, solve, make rows
- :mod:`~nlpik.experiments.executors` — serial, process (a pool with a watchdog), dask
- :mod:`~nlpik.experiments.store` — the results store of a run directory
  (``docs/results-schema.md``)
- :mod:`~nlpik.experiments.runner` — :func:`run_experiment`: resume, progress, run.json, final
  tables
"""

from __future__ import annotations

from nlpik.experiments.cases import Case, expand
from nlpik.experiments.config import Config, load_config
from nlpik.experiments.runner import RunOutcome, run_experiment

__all__ = ["Case", "Config", "RunOutcome", "expand", "load_config", "run_experiment"]
