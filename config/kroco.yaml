# Parameters of the three kroco_ros nodes (ROS 2 parameter YAML). What each allows:
# docs/robustness.md ("What each parameter allows"); a value outside it ends the node at
# start with one line (exit 2), `kroco launch` refuses the file before starting anything.
kroco_driver:
  ros__parameters:
    rate_hz: 250.0              # sample rate of wrench, pose and gripper (50..1000)
    joint_state_rate_hz: 50.0   # (0..1000]
    skills: [touch, press, press_and_slide, contour, insert, hand_over, turn, push]
    seed: 0                     # >= 0
    repeat: true                # keep demonstrating the sequence
    frame_id: base
    realtime: true
    start_delay_s: 1.0          # 0..3600
    wait_for_graph_s: 30.0      # first wait for segmenter and classifier to subscribe (0..3600)
    exit_when_done: false
    # teacher none: no scripted teacher, the arm follows target_frame, target_wrench,
    # gripper_command and abort (docs/simulation.md "Commanding the simulated arm").
    teacher: scripted           # scripted, none
    environment: table          # teacher none: the scene (sim/scenes.yaml, docs/robustness.md)
    tool: gripper               # teacher none: gripper, bar, cylinder, plug
    max_target_step_m: 0.05     # a farther target_frame is moved this close to the tool
    max_target_step_rad: 0.3
    max_force_n: 40.0           # |target_wrench| limits
    max_torque_nm: 4.0
    command_timeout_s: 0.1      # target_wrench falls to zero after this long without one
    abort_hold_s: 0.5           # after an abort every command is ignored this long
    # teacher none: the environment moved, turned, re-materialed (kroco launch --execute)
    environment_offset: [0.0, 0.0, 0.0]   # [m]
    environment_yaw_deg: 0.0
    environment_tilt_deg: 0.0
    environment_friction: 0.0   # 0: the scene's
    environment_stiffness: 0.0  # [N/m]; 0: the scene's

kroco_segmenter:
  ros__parameters:
    # Segmentation: the defaults of core/recognition/segmentation.py SegmentationParams, written out
    # to be seen and changed here (tests/core/test_defaults.py keeps them equal).
    force_threshold: 2.0        # delta_f [N], (0..10000]
    torque_threshold: 0.3       # delta_m [Nm], (0..1000]
    gap_s: 0.25                 # free-motion gaps shorter than this are merged (paper: 250 ms)
    min_duration_s: 0.05
    min_samples: 3
    max_window_s: 60.0          # a longer contact is closed, a new window started (warning)
    max_window_samples: 100000  # the same in samples (2..1000000)
    open_update_s: 0.25         # an open contact's samples so far, this often (0: none)
    frame_id: base
    # Time and value rules (docs/robustness.md).
    clock_jump_s: 1.0           # a wrench stamp farther than this from the stream: other clock
    clock_confirm_samples: 20   # a new clock is followed after this many samples on it ...
    clock_confirm_s: 0.1        # ... spanning this long, none on the old clock between
    clock_quiet_s: 2.0          # ... and (live) nothing heard on the old clock for this long
    max_force_n: 10000.0        # |f| beyond this is refused (no measurement)
    max_torque_nm: 1000.0       # |m| beyond this is refused
    max_speed_m_s: 10.0         # a pose moving faster than this from the last one is refused
    # Sensor inputs (docs/real_arms.md; a profile in config/profiles/ sets them for an arm).
    wrench_topic: wrench
    pose_topic: pose
    gripper_topic: gripper
    gripper_source: gripper_state   # gripper_state | joint_states | none
    pose_tolerance_s: 0.1           # poses farther than this from a wrench stamp are not used
    gripper_max_age_s: 0.5          # an older gripper state is UNKNOWN
    wrench_frame: base              # base | sensor (then sensor_position/_orientation)
    wrench_sign: 1.0
    moment_point: [0.0, 0.0, 0.0]   # moments about this point, TCP frame [m] (the TCP)
    sensor_qos: reliable            # reliable | best_effort
    # Signal conditioning (docs/conditioning.md), all off: the wrench as the driver sends it.
    filter_cutoff_hz: 0.0       # causal Butterworth low-pass cutoff [Hz]; 0 = off
    filter_rate_hz: 0.0         # the wrench's sample rate the filter is designed for [Hz]
    filter_order: 2             # 1..10
    compensate_payload: false   # subtract the weight and bias of payload_file
    payload_file: ''            # written by `kroco calibrate-payload`
    driver_subtracts_payload: false  # the driver already subtracts its configured payload
    rezero_when_still: false    # re-zero the bias whenever the tool is still and free

kroco_classifier:
  ros__parameters:
    model_path: ''              # empty: the shipped default model
    retrain_on_corrections: true
    corrections_path: ''        # empty: $XDG_DATA_HOME/kroco_ros/corrections.sqlite
    retrained_model_path: ''    # empty: model.npz beside the corrections store
    window_cache_size: 200      # labelled windows kept for corrections (1..100000)
    publish_instances: true     # a skill_instances message after each final label (docs/skills.md)

kroco_executor:
  ros__parameters:
    # A task program against the driver's command interface (docs/execution.md
    # "The executor node"); `kroco launch --execute PROGRAM` sets program_path.
    program_path: ''            # needed
    frame_id: base              # wrench and pose in it; the commands go in it
    input_timeout_s: 0.1        # hold, no wrench, when no wrench or pose came this long
    exit_when_done: true        # end with the program: 0 done, 1 failed or aborted
    realtime: true              # SCHED_FIFO where the machine allows it
    # Limits (core/execution ExecutionLimits): the defaults, written out to be changed here.
    max_force_n: 35.0           # any measured force above this fails at once
    force_margin: 1.6           # a skill's force above this x its set-point + 3 N fails
    max_speed: 0.1              # free moves and retreats [m/s]; a taught path is slowed to it
    approach_speed: 0.01        # the guarded approach [m/s]
    touch_speed: 0.005          # a touch's guarded approach [m/s]
    contact_n: 2.0              # contact: the force against the approach above this [N]
    search_m: 0.12              # an approach finding no contact this far fails [m]
    default_time_limit_s: 30.0  # a skill's time limit when its instance gives none [s]
