"""Runs read back and the paper's figures and claims: no rclpy, no MuJoCo.

``runs`` (RunData from messages, Run from a run folder), ``stats`` (95 % t-intervals),
``plots`` (what the figures share), ``report`` (``neony_report``), ``paper`` (the paper's own
figure forms and claims), ``page`` (the report's one page, ``index.html``).
"""
