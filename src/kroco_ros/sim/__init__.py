"""PyBullet simulation: the stand-in for a real arm. Its two folders follow the two
missions: `teaching/` (a person demonstrating the eight skills, for recognition) and
`ballbox/` (the ball-in-box task of the force policy); what both use (the compliant Panda
under torque control and the tools it holds) sits here.

Importing any of it imports PyBullet (slow): import it only where needed.
"""
