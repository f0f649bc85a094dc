"""Experiments that run the real nodes and print their figures (scripts, not tests).

Each module has a ``main()`` and runs as ``python -m neony_ros.experiments.<name>``.
"""
