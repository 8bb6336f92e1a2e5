# The simulator publishing like a real arm (`kroco demo --profile sim`,
# `kroco launch --profile sim`): the driver's sensor_style real_arm (sim/teaching/real_arm.py)
# puts the wrench in a flange sensor's frame with bias and noise, the pose at half the
# rate with stamps of its own, the gripper as finger JointStates at 20 Hz without effort;
# the segmenter is told so below, and recognises what it does from the clean stream.
kroco_driver:
  ros__parameters:
    sensor_style: real_arm

kroco_segmenter:
  ros__parameters:
    wrench_topic: wrench
    pose_topic: pose
    gripper_topic: finger_joint_states
    gripper_source: joint_states
    gripper_joints: [panda_finger_joint1, panda_finger_joint2]
    gripper_open_width: 0.08
    pose_tolerance_s: 0.1
    wrench_frame: sensor
    sensor_position: [0.0, 0.0, -0.1034]               # as RealArmStyle
    sensor_orientation: [0.0, 0.0, 0.3826834, 0.9238795]
    # The simulated moment is about the wrist sensor point (the model's convention), and
    # the simulated sensor measures about its own origin there: moments back to it.
    moment_point: [0.0, 0.0, -0.1034]
    wrench_sign: 1.0
    sensor_qos: reliable
    frame_id: base
