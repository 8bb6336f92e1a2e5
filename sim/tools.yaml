# Tools of the simulated teaching scenes (paper Fig. 7: bare gripper, grasped bar,
# grasped cylinder). Lengths in metres, masses in kilograms, in the hand frame: z points
# from the flange out through the fingers; the fingertips end 0.116 m below the flange.
# A grasped tool is fixed to the hand as one more link of the robot's model (rigid
# grasp), so gravity compensation includes it and its contacts are sensed.
gripper:
  shape: none
  grip_opening: 0.0        # fingers closed, nothing held
  tcp_offset: 0.116        # fingertips
bar:
  shape: box
  size: [0.02, 0.02, 0.16]  # x y z; z along the hand axis
  mass: 0.15
  top: 0.085               # the fingers hold the top 31 mm
  grip_opening: 0.02
cylinder:
  shape: cylinder
  radius: 0.0125
  length: 0.12
  mass: 0.2
  top: 0.085
  grip_opening: 0.025
plug:                      # a flat plug (a blade), held across its thickness
  shape: box
  size: [0.028, 0.01, 0.14]
  mass: 0.08
  top: 0.085
  grip_opening: 0.01
