"""What a window must be before the classifier labels it (core/recognition/classifier.py):
at least two samples, finite values, a wrench within any plausible limit, sample times
that increase. A window that is not is a `BadWindow` whose `kind` names the problem for
rate-limited logs, checked with as few passes over the samples as the verdict allows."""

from __future__ import annotations

import math

import numpy as np

from ..samples import Samples
from .join import MAX_FORCE_N, MAX_TORQUE_NM


def _peak_norm(v: np.ndarray) -> float:
    """The largest row norm of v (N, 3)."""
    with np.errstate(over='ignore'):  # 1e300 squared is inf: beyond any limit
        return float(np.sqrt(np.einsum('ij,ij->i', v, v).max()))


def _largest(v: np.ndarray) -> float:
    """The largest |component| of v: NaN or inf exactly when v holds a NaN or an inf (numpy's
    max and min propagate NaN; both are NaN then)."""
    return max(float(v.max()), -float(v.min()))


def _below(v: np.ndarray, limit: float, largest: float | None = None) -> bool:
    """Every row norm of the finite v (N, 3) at most `limit`. A row's norm is at most
    sqrt(3) < 1.75 times its largest component (`largest`, if the caller has it), so the
    largest component alone settles nearly every window (two whole-array reductions
    instead of a row-wise one)."""
    if 1.75 * (_largest(v) if largest is None else largest) <= limit:
        return True
    return _peak_norm(v) <= limit


#: What a label checks value by value besides the wrench: the resampled grid does not see
#: the stamps (it is built from them) or the gripper (not a Table I signal).
_OFF_THE_GRID = ('position', 'orientation', 'force', 'torque')


class BadWindow(ValueError):
    """A window that cannot be labelled; `kind` names the problem for rate-limited logs."""

    def __init__(self, kind: str, text: str):
        super().__init__(text)
        self.kind = kind


def check_window(window: Samples) -> None:
    """BadWindow unless `window` can be measured and labelled."""
    if len(window) < 2 or window.duration <= 0:
        raise BadWindow('short', f'{len(window)} sample(s), too short to measure')
    # The verdicts of a value-by-value check (NaN before the limit, the limit before
    # the features), with fewer passes over the samples (a 10 s window at 1 kHz holds
    # 130,000 values): the wrench's largest components, which the limit needs anyway,
    # are NaN or inf exactly when the wrench is; a NaN or inf in the pose reaches the
    # resampled grid and so a feature, which extract refuses. Only a refused window
    # is checked value by value, to name the reason.
    big_f, big_m = _largest(window.force), _largest(window.torque)
    if not (math.isfinite(big_f + big_m) and window.all_finite(skip=_OFF_THE_GRID)):
        raise BadWindow('nan', 'NaN or infinite values')
    if not (
        _below(window.force, MAX_FORCE_N, big_f) and _below(window.torque, MAX_TORQUE_NM, big_m)
    ):
        if not window.all_finite():
            raise BadWindow('nan', 'NaN or infinite values')
        f_max, m_max = _peak_norm(window.force), _peak_norm(window.torque)
        raise BadWindow(
            'limit',
            f'|f| up to {f_max:.3g} N, |m| up to {m_max:.3g} Nm: beyond any plausible '
            f'wrench ({MAX_FORCE_N:g} N, {MAX_TORQUE_NM:g} Nm)',
        )
    steps = np.diff(window.t)  # (NaN or inf in t were refused above)
    if not (steps > 0).all():
        if not window.all_finite():
            raise BadWindow('nan', 'NaN or infinite values')
        k = int(np.argmin(steps > 0))
        raise BadWindow('order', f'sample times not increasing (at sample {k + 1})')
