# Franka FR3 / Panda under franka_ros2, wrench from the arm's own estimate
# (`kroco launch --profile franka`, `kroco bag record --profile franka`,
# `kroco label --profile franka`). docs/real_arms.md explains every line.
#
# !! The wrench here is NOT measured: franka_robot_state_broadcaster's
# !! external_wrench_in_base_frame is libfranka's O_F_ext_hat_K, estimated from the joint
# !! torques. It therefore also contains the teacher's guiding hand, model errors and
# !! friction: during kinesthetic teaching the hand that moves the arm IS an external
# !! wrench. The arm is gravity-compensated, so hand and contact together accelerate it:
# !! pressing and holding, your hand pushes down what the table pushes up and the
# !! estimate reads about ZERO; guiding in free motion it reads your hand. Recognition
# !! sees guiding as contact and misses presses. Measured in simulation
# !! (bench/bench_franka_estimate.py, docs/real_arms.md): 6 of 24 demonstrations
# !! recognised (22 with a wrist sensor), 14 windows in free motion; thresholds from
# !! `kroco calibrate` (44 N) remove those and every contact with them. Use a wrist F/T
# !! sensor on the flange (profile franka_ft) for kinesthetic teaching; this profile only
# !! where no hand guides the arm, or to try things out.
kroco_segmenter:
  ros__parameters:
    wrench_topic: franka_robot_state_broadcaster/external_wrench_in_base_frame
    pose_topic: franka_robot_state_broadcaster/current_pose   # PoseStamped, frame 'base'
    gripper_topic: franka_gripper/joint_states                # JointState, no effort
    gripper_source: joint_states
    gripper_joints: [fr3_finger_joint1, fr3_finger_joint2]    # Panda: panda_finger_joint1/2
    gripper_open_width: 0.08      # sum of the two finger positions, fully open [m]
    gripper_closed_width: 0.002
    gripper_max_age_s: 0.5        # franka_gripper publishes its joint states at about 30 Hz
    pose_tolerance_s: 0.1
    wrench_frame: base            # already in the base frame, at the stiffness frame K (= TCP)
    # Moments about the flange, as the default model was trained (its simulated sensor
    # measures about the flange, 0-5 cm behind it): K is the end effector, 0.1034 m beyond
    # the flange with the Franka Hand (NE_T_EE; EE_T_K identity unless you changed it).
    # Another hand or a changed EE/K frame: minus your flange-to-K distance along z.
    moment_point: [0.0, 0.0, -0.1034]
    # libfranka: "forces applied by the robot to the environment are positive"; the
    # contract wants the wrench the environment applies to the robot: flip it.
    wrench_sign: -1.0
    # The estimate sits 1-2 N / 0.4 Nm away from zero while the arm moves or holds
    # something: thresholds well above that (`kroco calibrate` measures your arm's).
    force_threshold: 5.0
    torque_threshold: 1.0
    sensor_qos: reliable          # the broadcasters publish reliable
    # libfranka's model holds the end-effector load set in Desk (or setLoad): the estimate
    # has it subtracted already. A payload file must then be identified on this stream.
    driver_subtracts_payload: true
    # franka_bringup runs the controller manager, and so the state broadcaster, at 1 kHz;
    # the rate a low-pass filter is designed for (set filter_cutoff_hz to use one, e.g. 10:
    # the estimate's 0.3-1 N noise needs it, docs/conditioning.md).
    filter_rate_hz: 1000.0
    frame_id: base
    wrench_source_warning: >-
      the wrench is franka's estimate from joint torques (external_wrench_in_base_frame):
      it contains the teacher's guiding hand, which recognition takes for contact, and a
      press held by hand cancels out of it (about 0 N); for kinesthetic teaching use a
      wrist F/T sensor (profile franka_ft), as the paper does (docs/real_arms.md)
