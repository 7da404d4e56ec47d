"""Reading TOML configs with precise errors, shared by the experiment and motion configs.

- :mod:`~nlpik.config.validate` — :class:`~nlpik.config.validate.Table` and checks that name the
  file, the key path and what is valid
- :mod:`~nlpik.config.overrides` — ``--set KEY=VALUE`` overrides by dotted key path, and
  :func:`~nlpik.config.overrides.read_config`
"""
