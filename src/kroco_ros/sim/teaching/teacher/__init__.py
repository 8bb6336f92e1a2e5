"""The scripted teacher: one randomised demonstration plan per skill (paper Sec. III-A),
a module per skill; `PLANNERS` names them by skill id.

Every plan is approach in free motion, the contact interaction, retreat. The teacher's
hand guides the compliant robot through impedance targets; along a surface normal it
limits the pushing force (force control), the way a person presses with a chosen force.
The building blocks the plans share are in primitives.py (and pressing.py for the three
plans that press on a surface). All positions are in the world (table) frame;
`scene.env` says where things are.
"""

from __future__ import annotations

from .contour import plan_contour
from .hand_over import plan_hand_over
from .insert import plan_insert
from .press import plan_press
from .press_and_slide import plan_press_and_slide
from .push import plan_push
from .touch import plan_touch
from .turn import plan_turn

#: skill id -> planner(scene, rng) -> Plan
PLANNERS = {
    'touch': plan_touch,
    'press': plan_press,
    'press_and_slide': plan_press_and_slide,
    'contour': plan_contour,
    'insert': plan_insert,
    'hand_over': plan_hand_over,
    'push': plan_push,
    'turn': plan_turn,
}

__all__ = ['PLANNERS']
