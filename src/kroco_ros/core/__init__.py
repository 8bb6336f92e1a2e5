"""The pure core of kroco_ros: numpy, SciPy, scikit-learn and h5py, never rclpy or PyBullet.

The same code runs live in the nodes, offline on bags and in training.
"""
