"""The rclpy plumbing every node shares: topics and QoS, the executor, the process, parameters.

``topics`` (each topic's type and QoS), ``executor`` (LeanExecutor), ``env`` (DDS on loopback,
domains), ``process`` (a node's process: signals, the start gate, exit), ``parameters`` (typed
configs as ROS parameters), ``waiting``, ``messages``, ``wire`` and ``scene_wire`` (CDR bytes of
the sim's hot path), ``sim_client`` (a module's calls to the sim), ``bag_qos`` (recorded QoS),
``inprocess`` (several nodes on one executor, for tests and benchmarks).
"""
