"""Kinesthetic teaching of the eight skills: the environments and tools of the paper's
dataset, a wrist F/T sensor, teaching styles, and a scripted teacher for each skill.

`TeachingSession` streams samples for the live driver; `generate` writes KROCO-layout
datasets.
"""

from .session import Annotation, Demonstration, Sample, TeachingSession

__all__ = ['Annotation', 'Demonstration', 'Sample', 'TeachingSession']
