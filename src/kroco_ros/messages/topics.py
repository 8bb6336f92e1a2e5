"""The contract's topics (docs/contract.md "Topics") and their message types: the one table.

Plain data with no imports, so the command line can name the topics without loading
rosbags or rclpy.
"""

from __future__ import annotations

#: Contract topics -> message type, in rosbags' type naming (package/msg/Name).
CONTRACT_TOPICS: dict[str, str] = {
    'wrench': 'geometry_msgs/msg/WrenchStamped',
    'pose': 'geometry_msgs/msg/PoseStamped',
    'gripper': 'kroco_msgs/msg/GripperState',
    'joint_states': 'sensor_msgs/msg/JointState',
    'annotations': 'kroco_msgs/msg/SkillAnnotation',
    'contact_windows': 'kroco_msgs/msg/ContactWindow',
    'skill_labels': 'kroco_msgs/msg/SkillLabel',
    'skill_corrections': 'kroco_msgs/msg/SkillCorrection',
    # The force policy's (docs/policy.md): what the arm is told to do, what the teacher feels.
    'joint_velocity_commands': 'std_msgs/msg/Float64MultiArray',
    'conditioned_wrench': 'geometry_msgs/msg/WrenchStamped',
}

#: The sensor topics the segmenter joins (wrench, pose, gripper).
SENSOR_TOPICS: tuple[str, ...] = ('wrench', 'pose', 'gripper')
