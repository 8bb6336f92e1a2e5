"""Signal conditioning of the wrench before anything uses it (second paper, Sec. III:
"filtering processes"; issue 13 item 4): what a still, free sensor reads besides contact
taken out, and the noise smoothed. Both missions use it: the segmenter's stream, through
its conditioning hook, and the force policy.

- `payload.py`: the payload's weight and the sensor bias, identified from still poses
  and subtracted in any orientation; the payload file.
- `stillness.py`: the blocks through which the tool was held still.
- `rezero.py`: re-zeroing the bias whenever the tool is still and free.
- `lowpass.py`: the causal Butterworth low-pass, streaming and offline alike.
- `conditioner.py`: the three in order on every joined sample, and their parameters.

Everything here works on the wrench as the stream hands it on: in the base frame, with
the moment about a point fixed to the tool (the sensor point or the TCP), and the pose's
orientation (TCP to base, x y z w). Quantities fixed to the tool (centre of mass, sensor
bias) are expressed in the pose's frame; a fixed sensor-to-TCP rotation only renames
them, so no frame parameter is needed here.
"""

from .conditioner import ALLOWED, PARAMETERS, Conditioner, ConditioningParams, conditioning_params
from .lowpass import LowPassFilter
from .payload import PAYLOAD_FILE_VERSION, STANDARD_GRAVITY, Payload, PayloadError, identify_payload
from .rezero import BiasRezero, RezeroParams
from .stillness import (
    StillBlock,
    StillnessDetector,
    StillnessParams,
    merge_still_blocks,
    still_blocks,
)

__all__ = [
    'ALLOWED',
    'PARAMETERS',
    'PAYLOAD_FILE_VERSION',
    'STANDARD_GRAVITY',
    'BiasRezero',
    'Conditioner',
    'ConditioningParams',
    'LowPassFilter',
    'Payload',
    'PayloadError',
    'RezeroParams',
    'StillBlock',
    'StillnessDetector',
    'StillnessParams',
    'conditioning_params',
    'identify_payload',
    'merge_still_blocks',
    'still_blocks',
]
