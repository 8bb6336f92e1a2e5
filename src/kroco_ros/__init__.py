"""kroco_ros: recognising force-based robot skills online during kinesthetic teaching, and
learning a force policy from such demonstrations.

Layout (docs/architecture.md, the layer rule in tests/lint/test_layers.py):
    core/              the pure pieces both missions share (numpy; no rclpy): samples,
                       skills, geometry, conditioning, validation, atomic files
    core/recognition/  the first paper: segmentation, the stream join, Table I features,
                       the SVM skill model, training, corrections, the classifier
    core/policy/       the second paper: input ranking, HMM and GMR, the force policy
    messages/          ROS messages <-> core arrays, the topic table, QoS profiles
    bags/              recording, replaying and offline labelling of rosbag2 files
    sim/               PyBullet: the Panda (root), teaching/ the eight skills, ballbox/
                       the policy's task
    nodes/             the thin ROS 2 nodes: driver, segmenter, classifier, policy
    launch.py, cli/    the process supervisor and the `kroco` command line
"""

__version__ = '0.2.0'
