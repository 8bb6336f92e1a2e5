# The ball-in-box scene of the force-domain LfD paper (Rozo et al., Fig. 2), for
# src/kroco_ros/sim/ballbox/spec.py. Lengths in metres, masses in kilograms, angles in radians.
box:
  inner: [0.20, 0.20, 0.05]    # inner length (x), width (y), height (z)
  wall: 0.005
  mass: 0.40                   # a plastic container
  hole_width: 0.045            # the opening in the +x wall, next to the +y wall
  mount: 0.22                  # box centre along the hand's z axis from the sensor
ball:
  radius: 0.015                # steel: 7850 kg/m^3 gives 0.111 kg
  mass: 0.111
  friction: 0.4
  rolling_friction: 0.0002
arm:
  # Hand horizontal, pointing back to the base; hand x down, so the box lies level.
  home: [0.0, 0.6, 0.0, -1.7, 0.0, 0.7292, 0.7854]
  strategy_joints: [5, 6]      # panda_joint6 (about the box's x) and panda_joint7 (about its y)
  range: 0.45                  # strategy joints may move this far from home [rad]
  velocity_limit: 0.8          # [rad/s]
  acceleration_limit: 6.0      # [rad/s^2]
# The task: 'corner' (the paper's box above) or 'walls' (docs/policy.md: the hole in the
# middle of one of the four walls, which one varies per scene, the floor a ramp down to it;
# `hole_wall: 0..3` picks the wall, +x, +y, -x, -y, for the live driver).
task: corner
walls:
  slope: 0.06                  # the floor's slope down to the hole's wall [rad]
  hole_width: 0.06             # the hole, in the wall's middle, the box's full height
  mount: 0.32                  # box centre from the sensor: a hole facing the hand clears the fingers
physics_hz: 240
sample_hz: 120
sensor:                        # strain-gauge wrist sensor (docs/simulation.md): per-run bias, white noise
  force_bias: 0.3
  torque_bias: 0.01
  force_noise: 0.06
  torque_noise: 0.003
# Initial ball positions of the demonstrations, in the box frame (x to the hole wall,
# y to the wall next to the hole), as fractions of the free half-width.
trained_starts:
  - [-0.8, -0.8]
  - [0.0, -0.8]
  - [0.8, -0.8]
  - [-0.8, 0.0]
  - [0.0, 0.0]
  - [0.8, 0.0]
  - [-0.8, 0.8]
  - [0.0, 0.8]
