rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    writer: kroco_ros
  duration:
    nanoseconds: 54605345371
  files:
  - duration:
      nanoseconds: 54605345371
    message_count: 35729
    path: teaching_session.mcap
    starting_time:
      nanoseconds_since_epoch: 1798180792440650328
  message_count: 35729
  relative_file_paths:
  - teaching_session.mcap
  ros_distro: jazzy
  starting_time:
    nanoseconds_since_epoch: 1798180792440650328
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 10924
    topic_metadata:
      name: /wrench
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: geometry_msgs/msg/WrenchStamped
      type_description_hash: 
        RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
  - message_count: 10924
    topic_metadata:
      name: /pose
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 10924
    topic_metadata:
      name: /gripper
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: kroco_msgs/msg/GripperState
      type_description_hash: 
        RIHS01_5ff9fa49825b99e10b96a8f978bbe7d8a7db28a24933257bb632c285c7e33b5d
  - message_count: 2731
    topic_metadata:
      name: /joint_states
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 105
    topic_metadata:
      name: /contact_windows
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: kroco_msgs/msg/ContactWindow
      type_description_hash: 
        RIHS01_e0117394a25af5e502deedd642539b237a2dfa8fa6a6474c9e3d357a20099ed2
  - message_count: 105
    topic_metadata:
      name: /skill_labels
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: kroco_msgs/msg/SkillLabel
      type_description_hash: 
        RIHS01_c110bfea5eea718455caadad52589b9bb4f3fe4554bb0f9be384c5bad037df5b
  - message_count: 8
    topic_metadata:
      name: /skill_instances
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: kroco_msgs/msg/SkillInstance
      type_description_hash: 
        RIHS01_16706fa4a3a2f12f1aa5dc28c63f5d3d1b56f3940f1643167801a8fd0aae1655
  - message_count: 8
    topic_metadata:
      name: /annotations
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: kroco_msgs/msg/SkillAnnotation
      type_description_hash: 
        RIHS01_b844bfb1eff2bbc5fbada330c92c525fc3e42901975f440646108e632c41f44d
  version: 9
