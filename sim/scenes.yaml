# Scene descriptions of the simulated kinesthetic teaching (paper Sec. V-A, Fig. 8).
# Ranges [lo, hi] are drawn uniformly per demonstration. Lengths in m, forces in N,
# torques in Nm, masses in kg. Friction coefficients are the surface's own; the robot's
# fingers and tools have friction 1, and Bullet multiplies the two.

world:
  table_friction: 0.5
  base_yaw: [-3.14159, 3.14159]       # robot base yaw on the table [rad]
  reach: [0.45, 0.58]                 # work point distance in front of the base
  lateral: [-0.12, 0.12]              # and sideways from its forward axis

sensor:                               # wrist strain-gauge F/T sensor (SIM_NOTES)
  force_bias: 0.3                     # std of the per-demonstration bias, per axis
  torque_bias: 0.01
  force_noise: 0.06                   # std of the white noise, per axis and sample
  torque_noise: 0.003

environments:
  table: {kind: table}
  block:                              # a fixed wooden block on the table
    kind: block
    size: [[0.12, 0.2], [0.12, 0.2], [0.04, 0.15]]
    friction: 0.5
  surface_wood: {kind: surface, friction: 0.45}
  surface_rubber: {kind: surface, friction: 0.9}
  surface_steel: {kind: surface, friction: 0.25}
  surface_ptfe: {kind: surface, friction: 0.12}
  wooden_form:                        # a curved form: a half cylinder lying on the table
    kind: form
    radius: [0.07, 0.11]
    width: 0.2
    friction: 0.3
  box_edges:                          # contour along a box's sides, round a corner
    kind: box_edges
    tools: [bar, cylinder]            # the bare gripper's soft fingers catch on the corner
    size: [[0.1, 0.16], [0.2, 0.26], [0.06, 0.12]]
    corner_radius: [0.015, 0.03]      # its vertical edges are rounded
    friction: 0.3
  peg_hole:                           # a square hole in a fixed block, for a grasped peg
    kind: hole
    clearance: 0.001                  # per side
    depth: [0.03, 0.05]
    friction: 0.3
  valve:                              # a tap handle on a vertical revolute joint
    kind: valve
    friction_torque: [0.6, 1.6]
    knob: [0.05, 0.024, 0.03]         # x (grasped across y) y z
    height: 0.12
  person: {kind: person}              # a person's hand pulls on the tool (hand-over)
  loose_box:                          # a loose box pushed over the table
    kind: loose_box
    size: [[0.08, 0.14], [0.08, 0.14], [0.06, 0.1]]
    mass: [1.0, 2.0]
    friction: [0.4, 0.6]

# Tools and environments each skill is demonstrated with.
skills:
  touch: {tools: [gripper, bar, cylinder], environments: [table, block]}
  press: {tools: [gripper, bar, cylinder], environments: [table, block]}
  press_and_slide:
    tools: [gripper, bar, cylinder]
    environments: [surface_wood, surface_rubber, surface_steel, surface_ptfe]
  contour: {tools: [bar, cylinder, gripper], environments: [wooden_form, box_edges]}
  insert: {tools: [cylinder, bar], environments: [peg_hole]}
  hand_over: {tools: [bar, cylinder, gripper], environments: [person]}
  turn: {tools: [gripper], environments: [valve]}
  push: {tools: [gripper], environments: [loose_box]}
