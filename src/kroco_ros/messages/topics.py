"""The contract's topics (docs/contract.md "Topics") and their message types: the one table.

Every node, command, bag tool and benchmark names a topic by a constant here, never by a
string of its own. Plain data with no imports, so the command line can name the topics
without loading rosbags or rclpy. The names are relative: a namespace or a remapping
moves them as usual.
"""

from __future__ import annotations

WRENCH = 'wrench'
POSE = 'pose'
GRIPPER = 'gripper'
JOINT_STATES = 'joint_states'
ANNOTATIONS = 'annotations'
CONTACT_WINDOWS = 'contact_windows'
SKILL_LABELS = 'skill_labels'
SKILL_CORRECTIONS = 'skill_corrections'
SKILL_CORRECTION_RECEIPTS = 'skill_correction_receipts'
JOINT_VELOCITY_COMMANDS = 'joint_velocity_commands'
CONDITIONED_WRENCH = 'conditioned_wrench'
SKILL_INSTANCES = 'skill_instances'
TARGET_FRAME = 'target_frame'
TARGET_WRENCH = 'target_wrench'
GRIPPER_COMMAND = 'gripper_command'
ABORT = 'abort'
EXECUTION_STATUS = 'execution_status'

#: Contract topics -> message type, in rosbags' type naming (package/msg/Name).
CONTRACT_TOPICS: dict[str, str] = {
    WRENCH: 'geometry_msgs/msg/WrenchStamped',
    POSE: 'geometry_msgs/msg/PoseStamped',
    GRIPPER: 'kroco_msgs/msg/GripperState',
    JOINT_STATES: 'sensor_msgs/msg/JointState',
    ANNOTATIONS: 'kroco_msgs/msg/SkillAnnotation',
    CONTACT_WINDOWS: 'kroco_msgs/msg/ContactWindow',
    SKILL_LABELS: 'kroco_msgs/msg/SkillLabel',
    SKILL_CORRECTIONS: 'kroco_msgs/msg/SkillCorrection',
    SKILL_CORRECTION_RECEIPTS: 'kroco_msgs/msg/SkillCorrectionReceipt',
    # The force policy's (docs/policy.md): what the arm is told to do, what the teacher feels.
    JOINT_VELOCITY_COMMANDS: 'std_msgs/msg/Float64MultiArray',
    CONDITIONED_WRENCH: 'geometry_msgs/msg/WrenchStamped',
    # What a recognised skill is, for doing it again (docs/skills.md).
    SKILL_INSTANCES: 'kroco_msgs/msg/SkillInstance',
    # The driver's command interface (docs/contract.md "Commanding the arm"), shared by the
    # skill executor and teleoperation: the FZI cartesian_controllers' topics, a gripper
    # position, and the abort every commanding node obeys.
    TARGET_FRAME: 'geometry_msgs/msg/PoseStamped',
    TARGET_WRENCH: 'geometry_msgs/msg/WrenchStamped',
    GRIPPER_COMMAND: 'std_msgs/msg/Float64MultiArray',
    ABORT: 'std_msgs/msg/String',
    # kroco-executor's progress: the step, its phase, the outcome (docs/execution.md).
    EXECUTION_STATUS: 'std_msgs/msg/String',
}

#: The sensor topics the segmenter joins (wrench, pose, gripper).
SENSOR_TOPICS: tuple[str, ...] = (WRENCH, POSE, GRIPPER)

#: What the graph itself publishes (and the teacher's corrections to it): `kroco bag play`
#: leaves these out unless asked, so a recording played into a running graph is not
#: labelled twice, nor its old corrections applied to the new session's windows.
GRAPH_OUTPUTS: tuple[str, ...] = (
    CONTACT_WINDOWS,
    SKILL_LABELS,
    SKILL_CORRECTIONS,
    SKILL_CORRECTION_RECEIPTS,
    JOINT_VELOCITY_COMMANDS,
    CONDITIONED_WRENCH,
    SKILL_INSTANCES,
    TARGET_FRAME,
    TARGET_WRENCH,
    GRIPPER_COMMAND,
    ABORT,
    EXECUTION_STATUS,
)

#: Not a contract topic: the finger JointStates of the simulated driver publishing like a
#: real arm (its sensor_style real_arm; the segmenter reads them with config/profiles/sim.yaml).
FINGER_JOINT_STATES = 'finger_joint_states'
#: Not ours either: ROS's simulated time, which a bag player publishes (absolute, so never
#: moved by a namespace).
CLOCK = '/clock'
