# `make run` / `kroco demo`: the simulated teacher demonstrates a sequence once, then the
# graph stops and the accuracy is printed.
kroco_driver:
  ros__parameters:
    rate_hz: 250.0
    joint_state_rate_hz: 50.0
    skills: [touch, press, press_and_slide, contour, insert, hand_over, turn, push]
    seed: 1
    repeat: false
    frame_id: base
    realtime: true
    start_delay_s: 1.0
    wait_for_graph_s: 30.0      # first wait for segmenter and classifier to subscribe
    exit_when_done: true

kroco_segmenter:
  ros__parameters:
    force_threshold: 2.0
    torque_threshold: 0.3
    gap_s: 0.25
    frame_id: base

kroco_classifier:
  ros__parameters:
    model_path: ''
    retrain_on_corrections: true
    corrections_path: ''
    window_cache_size: 200
