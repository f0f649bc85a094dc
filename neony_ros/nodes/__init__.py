"""rclpy plumbing: one module per node; each translates messages and holds handles."""
