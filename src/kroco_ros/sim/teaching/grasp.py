"""The simulated gripper's grasp status, as a real gripper reports it (GripperState).

Moving (0) from a new finger command until the fingers stop, then holding (1) if an
object stopped them short of the command (or the hand holds a tool), else no object
(-1); unchanged until the next command. Shared by the scripted teaching session and the
commanded arm (session.py, commanded.py).
"""

from __future__ import annotations

FINGER_MOVING_SPEED = 0.005  # [m/s] both fingers: slower means they have stopped


class GraspStatus:
    def __init__(self, opening_cmd: float, holding: bool):
        self._cmd = opening_cmd
        self.status = 1 if holding else -1

    def update(self, robot, holding: bool) -> int:
        """The status after this step; `holding`: the hand holds its tool (and part)."""
        if robot.opening_cmd != self._cmd:
            self._cmd = robot.opening_cmd
            self.status = 0
        if self.status == 0 and robot.finger_speed < FINGER_MOVING_SPEED:
            blocked = robot.opening > robot.opening_cmd + 0.002
            self.status = 1 if (holding or blocked) else -1
        return self.status
