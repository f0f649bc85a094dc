"""Runs read back and the paper's figures and claims: no rclpy, no MuJoCo.

``runs`` (RunData from messages, Run from a run folder), ``frames`` (run folders as pandas
DataFrames, one row per trial: ``frames.trials(paths)``), ``stats`` (95 % t-intervals),
``plots`` (what the figures share), ``report`` (``neony_report``), ``paper`` (the paper's own
figure forms and claims), ``page`` (the report's one page, ``index.html``).
"""
