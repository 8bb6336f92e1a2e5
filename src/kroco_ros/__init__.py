"""kroco_ros: recognising force-based robot skills online during kinesthetic teaching.

Layout:
    core/    the pure part (numpy, scikit-learn; no rclpy): samples, segmentation,
             features, the skill model, datasets
    sim/     PyBullet simulation of a compliant Panda and a scripted teacher
    nodes/   the thin ROS 2 nodes: driver, segmenter, classifier
    bags/    recording, replaying and offline labelling of rosbag2 files
    cli/     the `kroco` command line
"""

__version__ = '0.2.0'
