"""Tools the robot holds (the grasped bar and cylinder of the paper's Fig. 7, the bare
gripper), described in sim/tools.yaml, and where the sim/ assets are."""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from pathlib import Path

import yaml


def sim_dir() -> Path:
    """The repository's sim/ directory (assets and scene descriptions)."""
    env = os.environ.get('KROCO_SIM_DIR')
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[3] / 'sim'


@dataclass(frozen=True)
class Tool:
    name: str
    shape: str  # 'none' (bare gripper), 'box' or 'cylinder'
    grip_opening: float  # finger distance while holding it [m]
    tcp_offset: float  # tool centre point along the hand's z axis [m]
    size: tuple[float, float, float] = (0.0, 0.0, 0.0)  # box
    radius: float = 0.0  # cylinder
    length: float = 0.0
    mass: float = 0.0
    top: float = 0.0  # where the tool starts along the hand's z axis
    # Held by the fingers as a body of its own, not fixed to the hand (a part the teacher
    # lets go: sim/teaching/parts.py); the robot's model is then the bare gripper's.
    loose: bool = False

    @property
    def held(self) -> bool:
        return self.shape != 'none'

    def urdf_link(self, parent: str) -> str:
        """URDF of the tool as a link fixed to `parent` (the hand)."""
        if self.shape == 'box':
            geom = '<box size="{} {} {}"/>'.format(*self.size)
            sx, sy, sz = self.size
            ixx, iyy, izz = ((sy**2 + sz**2) / 12, (sx**2 + sz**2) / 12, (sx**2 + sy**2) / 12)
        else:
            geom = f'<cylinder radius="{self.radius}" length="{self.length}"/>'
            r, h = self.radius, self.length
            ixx = iyy = (3 * r * r + h * h) / 12
            izz = r * r / 2
        m = self.mass
        z = self.top + self.length / 2
        return f'''
  <link name="kroco_tool">
    <inertial><origin xyz="0 0 0"/><mass value="{m}"/>
      <inertia ixx="{m * ixx}" ixy="0" ixz="0" iyy="{m * iyy}" iyz="0" izz="{m * izz}"/></inertial>
    <visual><geometry>{geom}</geometry><material name="tool_wood"><color rgba="0.7 0.5 0.3 1"/></material></visual>
    <collision><geometry>{geom}</geometry></collision>
  </link>
  <joint name="kroco_tool_joint" type="fixed">
    <parent link="{parent}"/><child link="kroco_tool"/><origin xyz="0 0 {z}" rpy="0 0 0"/>
  </joint>'''


@functools.cache
def load_tools() -> dict[str, Tool]:
    raw = yaml.safe_load((sim_dir() / 'tools.yaml').read_text())
    tools = {}
    for name, d in raw.items():
        shape = d['shape']
        if shape == 'box':
            sx, sy, sz = (float(v) for v in d['size'])  # x y z [m]
            size = (sx, sy, sz)
            length = size[2]
        else:
            size = (0.0, 0.0, 0.0)
            length = float(d.get('length', 0.0))
        top = float(d.get('top', 0.0))
        tcp = float(d['tcp_offset']) if 'tcp_offset' in d else top + length
        tools[name] = Tool(
            name,
            shape,
            float(d['grip_opening']),
            tcp,
            size,
            float(d.get('radius', 0.0)),
            length,
            float(d.get('mass', 0.0)),
            top,
        )
    return tools
