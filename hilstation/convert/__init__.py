"""Captures into the shapes other tools read: IMU measurements in SI units and ROS messages (pure)."""
