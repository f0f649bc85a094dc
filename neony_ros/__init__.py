"""neony_ros: a simulated infant humanoid that reproduces the "Trying anyways" elation model.

The model (``neony_ros.model``), physics (``neony_ros.physics``) and parameter specs
(``neony_ros.params``) import without rclpy; ``neony_ros.nodes`` holds the thin rclpy plumbing.
"""

__version__ = '0.1.0'
