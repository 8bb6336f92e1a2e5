"""PyBullet simulation of kinesthetic teaching: a compliant Panda with a wrist F/T sensor,
the environments and tools of the paper's dataset, and a scripted teacher for all eight
skills.

`TeachingSession` streams samples for the live driver; `generate` writes KROCO-layout
datasets. Importing this package imports PyBullet (slow): import it only where needed.
"""

from .session import Annotation, Demonstration, Sample, TeachingSession

__all__ = ['Annotation', 'Demonstration', 'Sample', 'TeachingSession']
