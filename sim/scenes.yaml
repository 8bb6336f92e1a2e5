# Scene descriptions of the simulated kinesthetic teaching (paper Sec. V-A, Fig. 8).
# Ranges [lo, hi] are drawn uniformly per demonstration. Lengths in m, forces in N,
# torques in Nm, masses in kg. Friction coefficients are the surface's own; the robot's
# fingers and tools have friction 1, and Bullet multiplies the two.

world:
  table_friction: 0.5
  base_yaw: [-3.14159, 3.14159]       # robot base yaw on the table [rad]
  reach: [0.45, 0.58]                 # work point distance in front of the base
  lateral: [-0.12, 0.12]              # and sideways from its forward axis

mounting:                             # drawn per demonstration (docs/simulation.md)
  base_height: [-0.08, 0.12]          # robot base above the table top (pedestal) [m]
  sensor_offset: [-0.05, 0.0]         # moment reference point below (+) the flange [m]:
                                      # an adapter plate or the sensor's own height
  grasp_shift: [-0.012, 0.012]        # a held tool sits this much deeper in the fingers

# Teaching styles (sim/teaching/style.py), drawn per demonstration.
styles:
  speed: [0.5, 2.0]                   # pace factor, log-uniform: 1 nominal, 2 twice as fast
  guarded_speed_exponent: 0.35        # moves into contact go speed**0.35 as fast: people
                                      # slow down before they touch
  max_acceleration: 2.0               # [m/s^2] free moves are hurried at most up to this
  force_floor: 2.8                    # [N] a style never presses lighter than this
  tremor: [0.5, 2.5]                  # the hand's tremor amplitude, times the nominal
  hesitation:
    probability: 0.5                  # of one hesitation per demonstration
    pause: [0.15, 0.6]                # [s] standing still
    slow: [0.25, 0.6]                 # the pace in a slowed stretch, times the style's
    slow_for: [0.4, 1.2]              # [s] of planned time the stretch spans
  skills:                             # how hard (force) and how long (dwell) per skill
    touch: {force: [0.85, 1.3], dwell: [0.6, 1.5], hesitate_in_contact: []}
    press: {force: [0.7, 1.5], dwell: [0.6, 2.0]}
    press_and_slide: {force: [0.7, 1.4], dwell: [0.6, 1.8]}
    contour: {force: [0.75, 1.4], dwell: [0.6, 1.8]}
    insert: {force: [0.75, 1.3], dwell: [0.6, 1.8]}
    hand_over: {force: [0.7, 1.4], dwell: [0.6, 1.8]}
    turn: {force: [1.0, 1.0], dwell: [0.6, 1.8]}
    push: {force: [1.0, 1.0], dwell: [0.6, 1.8], hesitate_in_contact: [slow]}
                                      # a pushed box stops when the hand does

# Teaching-style families (issue 19 item 2, sim/teaching/families.py): how a teacher goes
# about a skill, beyond pace, force and dwell. Per dimension: the skills it applies to and
# the probability of each value, the first value the default (the teacher as before
# families existed). A dimension `implied_by: environment` is not drawn on its own: its
# value picks the environment, among those of the skill's list tagged `family: {dim:
# value}` (untagged environments are the default value's). Values are unique across
# dimensions: a dataset entry's `family` attribute names its non-default ones ('plain':
# none). Drawn per demonstration from a stream of its own, so the other draws stay put.
families:
  surface:                            # the surface's orientation: the hand follows its normal
    skills: [touch, press, press_and_slide]
    implied_by: environment
    values: {table: 0.6, wall: 0.2, incline: 0.2}
  path:                               # contours along straight edges and simple curves (a
    skills: [contour]                 # form, a box's corner, a post) or round a free-form
    implied_by: environment           # outline
    values: {straight: 0.7, free_form: 0.3}
  turning:                            # grasping a head (knob, valve, cap, dial, key), or a
    skills: [turn]                    # lever or a crank with the bare gripper
    implied_by: environment
    values: {grasp: 0.6, lever: 0.25, crank: 0.15}
  search:                             # feeling for the hole, the edge, the button first
    skills: [touch, press, insert]
    values: {none: 0.7, search: 0.3}
  # Listed last: each dimension of a skill takes the next number of the family stream,
  # so a dimension added to a skill after the others leaves their draws as they were.
  ending:                             # how the contact ends: the peg pulled out again, or
    skills: [insert]                  # let go in its hole (sim/teaching/parts.py)
    values: {withdrawn: 0.6, let_go: 0.4, handed_on: 0.0}

sensor:                               # wrist strain-gauge F/T sensor (docs/simulation.md)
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
  foam_pad:                           # a compliant pad (foam, rubber mat) on the table
    kind: pad
    size: [[0.25, 0.35], [0.25, 0.35], [0.02, 0.04]]
    stiffness: [8000, 20000]          # contact stiffness [N/m]
    friction: 0.8
  surface_wood: {kind: surface, friction: 0.45}
  surface_rubber: {kind: surface, friction: 0.9}
  surface_steel: {kind: surface, friction: 0.25}
  surface_ptfe: {kind: surface, friction: 0.12}
  # --- the surface family (touch, press, press-and-slide): a flat board at an angle;
  # tilt: of its face's normal from the vertical [deg]; facing: the normal's horizontal
  # part along the table axis this far off the direction to the robot base [deg] (the
  # Panda cannot point its hand straight forward low down: a wall is pressed from the
  # side, as a person stands beside a cabinet); size: up its face, across, thickness [m]
  wall:                               # an upright board: the hand presses horizontally
    kind: tilted
    family: {surface: wall}
    tilt: [90, 90]
    facing: [45, 90]
    height: [0.2, 0.35]               # the work point's height on its face [m]
    size: [0.5, 0.5, 0.04]
    friction: [0.12, 0.9]
  incline:                            # a board leaning on the table, rising away from the robot
    kind: tilted
    family: {surface: incline}
    tilt: [15, 45]
    facing: [45, 90]
    size: [0.4, 0.45, 0.04]
    friction: [0.12, 0.9]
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
  round_post:                         # contour round a fixed upright cylinder's side
    kind: post
    tools: [bar, cylinder]
    radius: [0.04, 0.08]
    height: [0.08, 0.14]
    friction: 0.3
  free_form:                          # contour round the side of a block with a free-form
    kind: free_form                   # outline (issue 19, family `path`): a smooth closed
    family: {path: free_form}         # curve, r(phi) = radius (1 + sum_k a_k cos(k phi +
    tools: [bar, cylinder]            # p_k)), k = 2, 3, 4, kept convex, extruded upright
    radius: [0.05, 0.08]
    harmonics: [[0.05, 0.15], [0.02, 0.06], [0.0, 0.03]]   # a_2, a_3, a_4
    height: [0.06, 0.12]
    friction: 0.3
  peg_hole:                           # a square hole in a fixed block, for a grasped peg
    kind: hole
    tools: [cylinder, bar]
    clearance: 0.001                  # per side
    depth: [0.03, 0.05]
    friction: 0.3
  valve:                              # a tap handle on a vertical revolute joint
    kind: valve
    tools: [gripper]
    friction_torque: [0.6, 1.6]
    knob: [0.05, 0.024, 0.03]         # x (grasped across y) y z
    height: 0.12
  person: {kind: person}              # a person's hand pulls on the tool (hand-over)
  # --- hand-over: the person's hand on the held object, never twisting it (forces on
  # its axis). Ranges the teacher's plan draws from: elevation of the pull [rad], force,
  # rise time of the pull, how far the teacher yields, where along the object
  # (fraction of its length out of the fingers, from the tip; fingers: their 3 cm).
  person_takes:                       # takes it: a quick tug away and down, anywhere on it
    kind: person
    elevation: [-0.9, 0.2]
    force: [8.0, 20.0]
    rise: [0.1, 0.25]
    yield: [0.01, 0.04]
    grip_along: [0.0, 1.0]
  person_gives:                       # gives it: pushes it up into the hand, steadily
    kind: person
    elevation: [0.6, 1.3]
    force: [4.0, 12.0]
    rise: [0.3, 0.7]
    yield: [0.003, 0.015]
    grip_along: [0.3, 1.0]
  person_palm:                        # a palm (a body: contact) presses it toward the robot or sideways, along a table axis
    kind: person_palm
    palm_mass: 0.05
    elevation: [0.0, 0.0]             # horizontal
    force: [4.0, 12.0]
    rise: [0.2, 0.5]
    yield: [0.005, 0.025]
    grip_along: [0.2, 0.7]            # the bare gripper: at its fingertips
  loose_box:                          # a loose box pushed over the table
    kind: loose_box
    size: [[0.08, 0.14], [0.08, 0.14], [0.06, 0.1]]
    mass: [1.0, 2.0]
    friction: [0.4, 0.6]
  # --- push: loose objects of other masses, shapes and grounds (friction: object on
  # the ground under it; the pushing force is about friction x mass x g).
  heavy_box:                          # a big, heavy crate on the table
    kind: loose_object
    size: [[0.14, 0.2], [0.14, 0.2], [0.07, 0.11]]
    mass: [3.0, 5.0]
    friction: [0.35, 0.5]
  can:                                # an upright cylinder (a tin) sliding on the table
    kind: loose_object
    shape: cylinder
    tools: [bar, cylinder]            # it nests between the open fingers and slips out
    radius: [0.035, 0.05]
    height: [0.08, 0.12]
    mass: [1.0, 2.5]
    friction: [0.4, 0.6]
  box_on_ptfe:                        # a heavier box on a slippery PTFE sheet
    kind: loose_object
    ground: ptfe
    size: [[0.08, 0.14], [0.08, 0.14], [0.06, 0.1]]
    mass: [2.5, 4.0]
    friction: [0.12, 0.2]
  box_on_rubber:                      # a light box on a rubber mat
    kind: loose_object
    ground: rubber
    size: [[0.08, 0.12], [0.08, 0.12], [0.05, 0.08]]
    mass: [0.4, 0.9]
    friction: [0.8, 1.0]
  # --- insert: other holes, pegs and parts (clearance per side)
  round_hole:                         # a round hole (12 staves) for the peg
    kind: hole
    shape: round
    tools: [cylinder, bar]
    clearance: 0.001
    depth: [0.03, 0.05]
    friction: 0.3
  socket:                             # a narrow slot for a flat plug
    kind: hole
    shape: slot
    tools: [plug]
    clearance: 0.0008
    depth: [0.02, 0.035]
    friction: 0.4
  sliding_part:                       # a square hole in a part on a rail: it gives way
    kind: hole
    tools: [cylinder, bar]
    clearance: 0.001
    depth: [0.03, 0.045]
    friction: 0.3
    mass: [0.3, 0.8]
    rail_friction: [3.5, 6.0]         # Coulomb friction of the rail [N]
  # --- turn: round heads on a vertical spindle with friction (angle: how far the
  # teacher turns [rad]; post: what the head sits on)
  knob:                               # a round knob on a short post
    kind: spindle
    head: knob
    tools: [gripper]
    head_radius: [0.018, 0.026]
    head_height: [0.02, 0.03]
    height: [0.08, 0.14]
    post_radius: [0.008, 0.012]
    friction_torque: [0.45, 0.9]
    angle: [0.6, 1.6]
  bottle_cap:                         # a screw cap on a bottle (held fixed)
    kind: spindle
    head: cap
    tools: [gripper]
    head_radius: [0.013, 0.017]
    head_height: [0.016, 0.022]
    height: [0.14, 0.2]
    post_radius: [0.03, 0.04]
    friction_torque: [0.5, 1.1]
    angle: [1.0, 1.8]
  dial:                               # a wide rotary dial with a rubber face: a held tool
    kind: spindle                     # is pressed onto its centre and twisted, friction
    head: dial                        # at the tip carries the torque
    tools: [cylinder, bar]
    head_radius: [0.025, 0.035]
    head_height: [0.015, 0.025]
    height: [0.06, 0.12]
    post_radius: [0.01, 0.015]
    face_friction: [1.2, 1.6]
    friction_torque: [0.015, 0.04]
    press: [12.0, 20.0]               # how hard the teacher presses the tool on it [N]
    angle: [0.6, 1.6]
  # --- turn with a key: the held tool seated in the head's drive turns it like a grasp
  # (sim/teaching/spindles.py KeyDrive); press: how hard the teacher keeps the key seated [N]
  square_drive:                       # a valve's square drive, the bar as its key
    kind: spindle
    head: square_drive
    drive: square
    tools: [bar]
    head_radius: [0.02, 0.03]
    head_height: [0.02, 0.03]
    height: [0.06, 0.12]
    post_radius: [0.012, 0.018]
    friction_torque: [0.5, 1.5]
    press: [2.5, 5.0]
    angle: [0.6, 1.6]
  slotted_screw:                      # a large slotted screw, the flat plug as the blade
    kind: spindle
    head: slotted_screw
    drive: slot
    tools: [plug]
    head_radius: [0.018, 0.025]
    head_height: [0.012, 0.02]
    height: [0.04, 0.1]
    post_radius: [0.008, 0.012]
    friction_torque: [0.4, 1.2]
    press: [2.5, 5.0]
    angle: [0.8, 1.8]
  # --- turn by a lever or a crank with the bare gripper (issue 19, family `turning`;
  # sim/teaching/levers.py): a handle on a revolute joint with Coulomb friction, grasped
  # off the axis; the hand follows the arc (lever) or the circle (crank). length: the
  # bar from the axis; grip: how far in from its end the fingers close; bar: its width
  # (across the fingers) and thickness (along the axis); span: the bar's angle stays
  # within [rad]; angle: how far it is turned [rad].
  lever:                              # a ball valve's lever: a bar on a vertical axis
    kind: lever
    family: {turning: lever}
    axis: vertical
    tools: [gripper]
    length: [0.12, 0.18]
    grip: [0.015, 0.04]
    bar: [0.02, 0.014]
    height: [0.06, 0.12]
    post_radius: 0.015
    friction_torque: [0.6, 1.6]
    angle: [0.7, 1.4]
  machine_lever:                      # an upright lever on a horizontal axis (a machine's
    kind: lever                       # control lever, a gear stick), swung to and fro
    family: {turning: lever}
    axis: horizontal
    tools: [gripper]
    length: [0.14, 0.2]
    grip: [0.015, 0.035]              # its top in the fingers
    bar: [0.02, 0.014]
    height: [0.04, 0.08]
    post_radius: 0.015
    friction_torque: [0.6, 1.4]
    angle: [0.5, 0.9]
    span: [-0.5, 0.5]                 # from the vertical
  crank:                              # a winch's crank: an arm on a vertical axis, an
    kind: crank                       # upright handle spinning on a pin at its end
    family: {turning: crank}
    tools: [gripper]
    radius: [0.06, 0.1]
    height: [0.06, 0.11]
    arm: [0.025, 0.012]
    handle_radius: [0.01, 0.0125]
    handle_length: [0.05, 0.07]
    post_radius: 0.015
    pin_friction: 0.02
    friction_torque: [0.4, 1.0]
    angle: [3.2, 8.2]                 # half a turn to 1.3 turns

# Tools and environments each skill is demonstrated with.
skills:
  touch:
    tools: [gripper, bar, cylinder]
    environments: [table, block, foam_pad, wall, incline]
  press:
    tools: [gripper, bar, cylinder]
    environments: [table, block, foam_pad, wall, incline]
  press_and_slide:
    tools: [gripper, bar, cylinder]
    environments: [surface_wood, surface_rubber, surface_steel, surface_ptfe, wall, incline]
  contour:
    tools: [bar, cylinder, gripper]
    environments: [wooden_form, box_edges, round_post, free_form]
  insert:
    tools: [cylinder, bar, plug]
    environments: [peg_hole, round_hole, socket, sliding_part]
  hand_over:
    tools: [bar, cylinder, gripper]
    environments: [person, person_takes, person_gives, person_palm]
  turn:
    tools: [gripper, cylinder, bar, plug]
    environments: [valve, knob, bottle_cap, dial, square_drive, slotted_screw, lever,
                   machine_lever, crank]
  push:
    tools: [gripper, bar, cylinder]
    environments: [loose_box, heavy_box, can, box_on_ptfe, box_on_rubber]
