"""The nodes' configuration above every config class: the registry, overrides, files, docs.

``registry`` (the one table of nodes), ``overrides`` (``--set`` / ``--sweep``), ``files``
(params files: read, check, address a node's section), ``docs`` (docs/nodes.md's tables).
Plain Python, no rclpy.
"""
