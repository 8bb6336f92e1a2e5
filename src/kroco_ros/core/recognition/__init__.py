"""Skill recognition, the first paper (*Identification of Common Force-based Robot Skills
from the Human and Robot Perspective*): threshold segmentation with gap merging, the 30
features of its Table I (and two of this project's), the RBF SVM and its training, the teacher's corrections, and the
KROCO-layout dataset they learn from.

Pure like the rest of `core`: numpy and scikit-learn, never rclpy. It imports only the
pieces in `core` that both missions share, never `core.policy`.
"""
