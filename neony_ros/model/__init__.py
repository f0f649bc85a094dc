"""The paper's model as plain Python: affect (frustration, elation) and Q-learning. No rclpy."""
