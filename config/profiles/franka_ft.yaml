# Franka FR3 / Panda under franka_ros2 with a wrist F/T sensor on the flange (what the
# paper uses). The sensor's own driver publishes its WrenchStamped in the sensor frame:
# remap wrench_topic to it and give the sensor's mounting below. docs/real_arms.md.
kroco_segmenter:
  ros__parameters:
    wrench_topic: ft_sensor/wrench          # your sensor driver's topic
    pose_topic: franka_robot_state_broadcaster/current_pose
    gripper_topic: franka_gripper/joint_states
    gripper_source: joint_states
    gripper_joints: [fr3_finger_joint1, fr3_finger_joint2]
    gripper_open_width: 0.08
    gripper_closed_width: 0.002
    gripper_max_age_s: 0.5
    pose_tolerance_s: 0.1
    wrench_frame: sensor
    # Where the sensor frame is in the TCP frame (current_pose is the end effector, by
    # default 0.1034 m beyond the flange along z with the Franka Hand): sensor origin
    # 0.1034 m back from the TCP; its axes as the flange's (adjust to your mounting).
    sensor_position: [0.0, 0.0, -0.1034]
    sensor_orientation: [0.0, 0.0, 0.0, 1.0]
    # Moments about the flange, as the default model was trained: the sensor's own origin
    # (its measuring point on the flange side; move both if your sensor says otherwise).
    moment_point: [0.0, 0.0, -0.1034]
    wrench_sign: 1.0              # most F/T sensors report the wrench they feel: check it
    force_threshold: 2.0          # the paper's thresholds suit a wrist sensor
    torque_threshold: 0.3
    sensor_qos: reliable          # best_effort if your sensor driver publishes best effort
    # A separate sensor's driver knows nothing of the tool: the hand's and tool's weight
    # are on it (compensate_payload with a file from kroco calibrate-payload).
    driver_subtracts_payload: false
    filter_rate_hz: 0.0           # your sensor driver's rate, if you use a low-pass filter
    frame_id: base
