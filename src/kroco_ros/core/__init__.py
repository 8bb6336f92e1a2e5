"""The pure core of kroco_ros: numpy and scikit-learn only, never rclpy.

The same code runs live in the nodes, offline on bags and in training.
"""
