"""The conditioner: the stream's conditioning hook, and its parameters.

Per sample, in this order: the payload's weight and the bias are subtracted at the
sample's own orientation (`payload.py`), the bias is re-zeroed if the tool is still and
free (`rezero.py`), and the compensated wrench is low-pass filtered (`lowpass.py`).
Filtering first would make the weight lag behind a rotation. The nodes and commands
give it flat parameters (`PARAMETERS`, `conditioning_params`): all off by default.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..parameters import (
    PATH,
    Allowed,
    Boolean,
    Integer,
    Number,
    ParameterError,
    check_fields,
    check_table,
    shown_value,
)
from .lowpass import LowPassFilter
from .payload import Payload, PayloadError
from .rezero import BiasRezero, RezeroParams


@dataclass(frozen=True)
class ConditioningParams:
    """Everything off by default: the conditioner then changes nothing."""

    cutoff_hz: float = 0.0  # low-pass cutoff; 0 = no filter
    rate_hz: float = 0.0  # the wrench's sample rate the filter is designed for
    order: int = 2
    payload: Payload | None = None  # subtract its weight and bias; None = none
    rezero: RezeroParams = field(default_factory=RezeroParams)
    # What the stream does (a profile's parameter); a payload identified the other way is
    # refused, so the driver's payload compensation and ours never add up.
    driver_subtracts_payload: bool = False

    # The flat parameters that set them (PARAMETERS below), and what each may be: rates
    # up to 10 kHz (no wrist sensor streams faster), the cutoff below half the rate
    # (Nyquist), a Butterworth of order 1 to 10 (its lag grows with the order: a higher
    # one would delay every contact's start by more than it smooths).
    PARAMETER_NAMES: ClassVar[dict[str, str]] = {
        'cutoff_hz': 'filter_cutoff_hz',
        'rate_hz': 'filter_rate_hz',
        'order': 'filter_order',
    }
    ALLOWED: ClassVar[dict[str, Allowed]] = {
        'cutoff_hz': Number(lo=0, hi=5_000),
        'rate_hz': Number(lo=0, hi=10_000),
        'order': Integer(1, 10),
    }

    def __post_init__(self) -> None:
        check_fields(self)
        if self.cutoff_hz > 0 and not self.cutoff_hz < self.rate_hz / 2:
            raise ParameterError(
                'filter_cutoff_hz',
                self.cutoff_hz,
                f'below half of filter_rate_hz (the wrench sample rate, {self.rate_hz:g} Hz)'
                if self.rate_hz > 0
                else '0 while filter_rate_hz (the wrench sample rate) is 0: set it to filter',
            )
        p = self.payload
        if p is not None and p.driver_subtracts_payload != self.driver_subtracts_payload:
            said = 'subtracted' if p.driver_subtracts_payload else 'did not subtract'
            now = 'does' if self.driver_subtracts_payload else 'does not'
            raise PayloadError(
                f'the payload was identified on a stream whose driver {said} the payload, '
                f'but this one {now}: its weight would be subtracted '
                f'{"twice" if self.driver_subtracts_payload else "not at all"}; '
                'identify it again on this stream (kroco calibrate-payload)'
            )

    @property
    def active(self) -> bool:
        return self.cutoff_hz > 0 or self.payload is not None or self.rezero.enabled


class Conditioner:
    """The conditioning hook of `core.recognition.stream.StreamSegmenter`: called with every
    joined sample, `conditioner(t_ns, force, torque, orientation_xyzw) -> (force, torque)`.

    Stateful: one Conditioner per stream; `condition` for recorded arrays.
    """

    def __init__(self, params: ConditioningParams = ConditioningParams()):
        self.params = params
        self.payload = params.payload
        self.filter = (
            LowPassFilter(params.cutoff_hz, params.rate_hz, params.order)
            if params.cutoff_hz > 0
            else None
        )
        self.rezero = BiasRezero(params.rezero) if params.rezero.enabled else None
        self.rezeroed = 0  # times the bias was re-zeroed

    def warnings(self) -> list[str]:
        return self.filter.warnings() if self.filter is not None else []

    def __call__(self, t_ns: int, force, torque, orientation_xyzw) -> tuple[np.ndarray, np.ndarray]:
        f = np.asarray(force, dtype=np.float64)
        m = np.asarray(torque, dtype=np.float64)
        if self.payload is not None:
            f, m = self.payload.subtract(f, m, orientation_xyzw)
        t = int(t_ns) * 1e-9
        if self.rezero is not None:
            residual = self.rezero.push(t, f, m, orientation_xyzw)
            if residual is not None:
                # Fixed to the sensor, it joins the bias (tool frame) from the next sample on.
                p = self.payload or Payload(
                    driver_subtracts_payload=self.params.driver_subtracts_payload
                )
                self.payload = p.with_bias(
                    np.asarray(p.force_bias) + residual[0], np.asarray(p.torque_bias) + residual[1]
                )
                self.rezeroed += 1
        if self.filter is None:
            return f, m
        y = self.filter.step(np.concatenate([f, m]), t)
        return y[:3], y[3:]

    def condition(self, t_ns, force, torque, orientation) -> tuple[np.ndarray, np.ndarray]:
        """A whole recorded stream (arrays), from a fresh state: the same values as
        calling this conditioner sample by sample (vectorised where nothing re-zeroes)."""
        t_ns = np.asarray(t_ns)
        force = np.asarray(force, dtype=np.float64)
        torque = np.asarray(torque, dtype=np.float64)
        if self.rezero is not None:
            out = [
                self(int(t_ns[k]), force[k], torque[k], orientation[k]) for k in range(len(t_ns))
            ]
            return np.array([o[0] for o in out]).reshape(-1, 3), np.array(
                [o[1] for o in out]
            ).reshape(-1, 3)
        f, m = force, torque
        if self.payload is not None and len(f):
            f, m = self.payload.subtract(f, m, orientation)
        if self.filter is None:
            return f, m
        y = self.filter.filter(np.concatenate([f, m], axis=1), t_ns.astype(np.int64) * 1e-9)
        return y[:, :3], y[:, 3:]


#: The nodes' and commands' parameters of conditioning, with their defaults (all off).
PARAMETERS = {
    'filter_cutoff_hz': 0.0,  # low-pass cutoff [Hz]; 0 = no filter
    'filter_rate_hz': 0.0,  # the wrench's sample rate [Hz] the filter is designed for
    'filter_order': 2,
    'compensate_payload': False,  # subtract the payload of `payload_file`
    'payload_file': '',  # from `kroco calibrate-payload`
    'driver_subtracts_payload': False,  # the driver already subtracts its configured payload
    'rezero_when_still': False,  # re-zero the bias whenever the tool is still and free
}
#: What each flat parameter may be (the filter's as ConditioningParams says).
ALLOWED: dict[str, Allowed] = {
    **{ConditioningParams.PARAMETER_NAMES[k]: v for k, v in ConditioningParams.ALLOWED.items()},
    'compensate_payload': Boolean(),
    'payload_file': PATH,
    'driver_subtracts_payload': Boolean(),
    'rezero_when_still': Boolean(),
}


def conditioning_params(**values) -> ConditioningParams:
    """ConditioningParams from the flat parameters of `PARAMETERS` (unknown names are an
    error); raises ValueError or PayloadError with one readable line."""
    unknown = sorted(set(values) - set(PARAMETERS))
    if unknown:
        raise ValueError(f'unknown conditioning parameter(s): {", ".join(unknown)}')
    v = {**PARAMETERS, **values}
    check_table(v, ALLOWED)
    payload = None
    if v['compensate_payload']:
        if not v['payload_file']:
            raise PayloadError(
                'parameter compensate_payload = True: needs a payload_file, which is empty'
            )
        try:
            payload = Payload.load(v['payload_file'])
        except PayloadError as e:  # named by the parameter that gave the file
            raise PayloadError(
                f'parameter payload_file = {shown_value(v["payload_file"])}: {e}'
            ) from None
    return ConditioningParams(
        cutoff_hz=float(v['filter_cutoff_hz']),
        rate_hz=float(v['filter_rate_hz']),
        order=v['filter_order'],
        payload=payload,
        rezero=RezeroParams(enabled=v['rezero_when_still']),
        driver_subtracts_payload=v['driver_subtracts_payload'],
    )
