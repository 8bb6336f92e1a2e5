"""The force policy, the second paper (learning a force-based task in the force domain):
input ranking by mutual information, an ergodic Gaussian HMM with HMM-weighted GMR, the
payload's inertial compensation, and the safety limits of the velocity commands.

Pure like the rest of `core`: numpy only, never rclpy. It imports only the pieces in
`core` that both missions share, never `core.recognition`.
"""
