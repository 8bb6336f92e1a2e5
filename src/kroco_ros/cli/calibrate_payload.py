"""`kroco calibrate-payload`: mass, centre of mass and bias from still poses (the code
lives with `kroco calibrate` in calibrate.py)."""

from .calibrate import add_payload_arguments as add_arguments
from .calibrate import run_payload as run

__all__ = ['add_arguments', 'run']
