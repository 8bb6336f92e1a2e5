"""Bag handling: rosbag2 recordings (MCAP or sqlite3) of the kroco graph.

Split by concern, like rosbags' own package: `errors`, `typestore` (Jazzy + kroco_msgs),
`writer`, `reader`, `info` and `offline` are pure Python (no rclpy: they work without a
ROS graph); `recorder`, `player` and `ros` are the rclpy side.
"""
