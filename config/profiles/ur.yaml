# Universal Robots e-Series under ur_robot_driver (`kroco launch --profile ur`).
# docs/real_arms.md explains every line.
kroco_segmenter:
  ros__parameters:
    # actual_TCP_force of the built-in sensor, at the TCP, in the tool frame (tool0 or
    # tool0_controller); the driver compensates the payload configured on the robot.
    wrench_topic: force_torque_sensor_broadcaster/wrench
    pose_topic: tcp_pose_broadcaster/pose        # PoseStamped of the TCP in 'base'
    gripper_topic: gripper
    gripper_source: none          # ur_robot_driver has no gripper; set yours here
    pose_tolerance_s: 0.1
    wrench_frame: sensor          # the tool frame: rotated into the base frame by the pose
    sensor_position: [0.0, 0.0, 0.0]     # already at the TCP
    sensor_orientation: [0.0, 0.0, 0.0, 1.0]
    # Moments about the flange (tool0), as the default model was trained: minus the TCP
    # offset set on the robot (Installation > TCP), e.g. [0.0, 0.0, -0.15] for a TCP
    # 15 cm beyond the flange. 0 is right only while the TCP is at the flange.
    moment_point: [0.0, 0.0, 0.0]
    wrench_sign: 1.0              # check it (docs/real_arms.md "Check the sign")
    # The built-in sensor is coarser than the paper's (UR5e: force precision 3.5 N,
    # torque 0.2 Nm): thresholds above its noise (`kroco calibrate` measures yours).
    force_threshold: 5.0
    torque_threshold: 0.5
    sensor_qos: reliable          # the broadcasters publish with the system default: reliable
    # actual_TCP_force has the payload set on the controller subtracted (RTDE): never
    # again here; a payload file must be identified on this stream.
    driver_subtracts_payload: true
    # ur_robot_driver's controller manager runs at 500 Hz on e-Series (125 Hz on CB3):
    # the rate a low-pass filter is designed for (set filter_cutoff_hz to use one).
    filter_rate_hz: 500.0
    frame_id: base
