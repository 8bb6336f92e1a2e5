"""Insert: find the hole where it moved, then a force-controlled descent along the taught
insertion axis with lateral compliance, to the taught depth (docs/execution.md).

Phases: approach (a guarded move along the insertion axis until the peg meets the part),
contact (the force ramps to a light search force), skill: search, then descent, then the
force held at the bottom; retreat (back out along the axis).

The search uses what the wrist measures, standing still on the part: where the peg's
face is supported. Over the flat top the support is the whole face (the moment about
the tool's axis point is nil); with part of the face over the hole, the support is the
rest, and the centre of pressure, r = (n x m) / f (m the moment about the tool centre
point, f the force along the axis), lies away from the hole. Standing still the lateral
force is nil, so the moment about the wrist's sensor point equals the moment about the
tool's tip (the lever between them is along the axis, as is the force). Probes stand
`PROBE_S` on a square spiral of `PROBE_STEP_M` until one feels the hole; then steps of
`CENTRE_STEP_M` against the centre of pressure until the peg drops by `DROP_M` along
the axis (it is in). No hole within `SEARCH_RADIUS_M`: failed.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import quat_mul, rotvec_between, rotvec_to_quat
from ..instances.instance import SkillInstance
from .controllers import (
    APPROACH,
    SKILL,
    Command,
    ExecutionLimits,
    Measured,
    SkillController,
    unit,
)

SEARCH_N = 4.0  # [N] the peg is pressed on the part this hard at a probe
PRESS_S = 0.15  # [s] the press at a probe settles this long
PROBE_S = 0.15  # [s] and is read this long
PROBE_STEP_M = 0.025  # the probes' spacing (the hole is felt up to about 2 cm off)
SEARCH_RADIUS_M = 0.065  # the hole moved at most 5 cm from where the peg touched, +1.5
MOVE_SPEED = 0.04  # [m/s] lifting and going across between probes
PECK_UP_M = 0.003  # lifted this far off the part between probes
PECK_SPEED = 0.01  # [m/s] coming down on a probe
AIR_TOL_M = 0.0005  # above a point, the tool comes down once this close to it
AIR_SETTLE_S = 0.6  # [s] or after this long (the spring's time constant is about 0.13 s)
PECK_S = 1.4  # [s] about one probe
COP_FEEL_M = 0.0015  # the centre of pressure this far off the axis: the hole is near
CENTRE_GAIN = 0.5  # a step against the centre of pressure: this times its offset,
CENTRE_STEP_M = 0.006  # at most this
WIGGLE_M = 0.002  # the lever's calibration: a wiggle across the axis this wide,
WIGGLE_S = 1.2  # [s] this long (two periods along each of two directions)
DROP_M = 0.004  # the peg this far deeper than the last touch-down: in the hole
DEPTH_TOL = 0.9  # the taught depth reached within this fraction: at the bottom
BOTTOM_HOLD_S = 0.3  # [s] the insertion force held at the bottom
DESCENT_SPEED = 0.01  # [m/s] into the hole (the impact on its bottom grows with it)
DESCENT_LEAD_M = 0.003  # the target leads the peg down the axis by at most this
SLOW_M = 0.006  # this far short of the taught depth the target leads by SLOW_LEAD_M only
SLOW_LEAD_M = 0.001
DEPTH_OVER_M = 0.005
STALL_M = 0.0005  # the descent going less than this in STALL_S, pushing: at the bottom
STALL_S = 0.3
BASELINE_PROBES = 3  # the first probes give the reading over the flat part
EDGE_M = 0.025  # near where the peg went off the part, the centre of pressure is no guide  # past the taught depth: the bottom is held by force


def _square_spiral(step: float, radius: float) -> list[np.ndarray]:
    """Offsets (x, y) of a square spiral from the origin, `step` apart, out to `radius`."""
    pts = [np.zeros(2)]
    x = y = 0
    dx, dy = 1, 0
    n, legs = 1, 0
    while max(abs(x), abs(y)) * step <= radius:
        for _ in range(n):
            x, y = x + dx, y + dy
            pts.append(np.array([x, y], dtype=float) * step)
        dx, dy = -dy, dx
        legs += 1
        if legs % 2 == 0:
            n += 1
    return pts


class Insert(SkillController):
    skill = 'insert'

    def __init__(self, inst: SkillInstance, limits: ExecutionLimits | None = None):
        super().__init__(inst, limits)
        a = unit(inst.motion_direction)
        if a.any():
            self.approach_dir = a
        self.depth = float(inst.distance)
        # Two directions across the axis for the search's spiral.
        e = np.eye(3)[int(np.argmin(np.abs(self.approach_dir)))]
        self.u = unit(np.cross(self.approach_dir, e))
        self.w = np.cross(self.approach_dir, self.u)
        self.probes = _square_spiral(PROBE_STEP_M, SEARCH_RADIUS_M)
        self.stage = 'search'
        self.k = 0  # the probe being gone to
        self.at = np.zeros(3)  # the lateral point being held (on the part's plane)
        self.t_stage = math.nan
        self.top = 0.0  # the part's top along the axis (from the contact)
        self.cop_log: list[np.ndarray] = []
        self.found = math.nan
        self.cursor = np.zeros(3)  # the lateral target, moving to `at`
        self._t_search = math.nan
        self.sub = 'press'  # pressed and read, lifted, moving across, coming down
        self.axial = 0.0  # the target along the axis while pecking
        self._stall_t, self._stall_d = math.nan, 0.0  # the descent's progress
        self.edges: list[np.ndarray] = []  # where the peg went off the part
        self._trimmed = False
        self.lever = 0.0  # [m] from the sensor's point to the tool centre point (fitted)
        self._cal: list[tuple[np.ndarray, np.ndarray]] = []
        self.cops: list[np.ndarray] = []  # each probe's centre of pressure

    def check(self) -> str:
        if not unit(self.inst.motion_direction).any():
            return 'no insertion axis (motion_direction)'
        if not math.isfinite(self.depth) or self.depth <= 0:
            return 'no depth (distance)'
        if not math.isfinite(self.set_force) or self.set_force <= 0:
            return 'no force'
        return ''

    def _depth_allowance(self) -> float:
        return self.depth  # in the hole the peg goes its depth past the first contact

    def force_cap(self) -> float:
        return self.limits.force_margin * max(self.set_force, SEARCH_N) + 3.0

    def _on_contact(self, m: Measured) -> Command:
        self.at = m.position.copy()
        self.cursor = m.position.copy()
        return self._contact(m)

    def _contact(self, m: Measured) -> Command:
        f0, f1 = self.f_contact, min(SEARCH_N, self.set_force)
        s = min((m.t - self.t_phase) / self.limits.ramp_s, 1.0)
        cmd = self._force_control(m, self.at, f0 + (f1 - f0) * s)
        if s >= 1.0:
            self._enter(SKILL, m)
            self.stage, self.t_stage = 'calibrate', m.t
            self.top = float(m.position @ self.approach_dir)
        return cmd

    def _deeper(self, m: Measured) -> float:
        """How much deeper than the part's top the peg is, along the axis [m]."""
        return float(m.position @ self.approach_dir) - self.top

    def _lever_terms(self, m: Measured) -> tuple[np.ndarray, np.ndarray]:
        """The tared moment and a x (the lateral force), both across the axis."""
        a = self.approach_dir
        f = m.force - self.bias
        g = np.cross(a, f - (f @ a) * a)
        tau = m.torque - self.torque_bias
        return tau - (tau @ a) * a, g

    def _calibrate(self, m: Measured) -> Command:
        """Wiggle the target across the axis (WIGGLE_M, along u then w) while pressed on
        the part at the first contact: the moment about the sensor's point changes with
        the lateral force by the lever between that point and the tool centre point, L
        (m = m_tip + L a x f_lateral), which this fits; the support's own moment stays
        put. A lateral force in a reading (an edge's slanted push) is then taken out."""
        t = m.t - self.t_stage
        tau, g = self._lever_terms(m)
        self._cal.append((tau, g))
        f_search = min(SEARCH_N, self.set_force)
        if t >= WIGGLE_S:
            taus = np.array([x for x, _ in self._cal])
            gs = np.array([y for _, y in self._cal])
            d_tau, d_g = taus - taus.mean(axis=0), gs - gs.mean(axis=0)
            den = float(np.sum(d_g * d_g))
            self.lever = float(np.sum(d_tau * d_g) / den) if den > 1e-6 else 0.0
            self.sub, self.t_stage, self.stage = 'press', m.t, 'search'
            return self._force_control(m, self.cursor, f_search)
        half = WIGGLE_S / 2
        along = self.u if t < half else self.w
        off = WIGGLE_M * math.sin(4 * math.pi * (t % half) / half)
        return self._force_control(m, self.cursor + off * along, f_search)

    def _cop(self, m: Measured) -> np.ndarray:
        """The centre of pressure's offset from the tool's axis, across it [m]."""
        a = self.approach_dir
        f = float(-(m.force - self.bias) @ a)
        if f < 0.5 * SEARCH_N:
            return np.zeros(3)
        tau, g = self._lever_terms(m)
        tau = tau - self.lever * g  # the moment about the tool centre point
        # m = r x F with F = -f a (the part pushes back along -a): a x m = -f r_perp.
        return -np.cross(a, tau) / f

    def _skill(self, m: Measured) -> Command:
        if self.stage == 'descend':
            return self._descend(m)
        if self.stage == 'back_out':
            return self._back_out(m)
        if self.stage == 'calibrate':
            return self._calibrate(m)
        if self.stage == 'bottom':
            deep = float((m.position - self.contact_p) @ self.approach_dir)
            held = self.limits.ramp_s + BOTTOM_HOLD_S
            if m.t - self.t_stage >= held and deep >= DEPTH_TOL * self.depth:
                return self._start_retreat(m)
            s_ = min((m.t - self.t_stage) / self.limits.ramp_s, 1.0)
            f_ref = self.f_contact + (self.set_force - self.f_contact) * s_
            return self._force_control(m, m.position, f_ref)
        return self._search(m)

    def _search(self, m: Measured) -> Command:
        """Peck: lift off the part by PECK_UP_M, go across to the next point, come down
        guarded until it pushes back (deeper than the last touch-down by DROP_M: in the
        hole), press SEARCH_N, read the centre of pressure standing; near the hole the
        next point is a step against it, else the next probe of the spiral. Lifting
        between points leaves no friction in the reading (a peg slid on the part keeps a
        moment from the friction that stopped it)."""
        a = self.approach_dir
        dt = min(max(m.t - self._t_search, 0.0), 0.05) if math.isfinite(self._t_search) else 0.0
        self._t_search = m.t
        t = m.t - self.t_stage
        f_search = min(SEARCH_N, self.set_force)
        lateral = m.position - (m.position @ a) * a
        if self.sub in ('press', 'down') and float(m.position @ a) > self.top + DROP_M:
            self.stage, self.t_stage, self.found = 'descend', m.t, m.t
            return self._descend(m)
        if self.sub == 'press':
            if t < PRESS_S:
                return self._force_control(m, self.cursor, f_search * min(t / 0.1, 1.0))
            self.cop_log.append(self._cop(m))
            if t < PRESS_S + PROBE_S:
                return self._force_control(m, self.cursor, f_search)
            cop = np.mean(self.cop_log, axis=0)
            self.cop_log.clear()
            self.cops.append(cop)
            # Relative to the probes' median: over the flat part the reading is not nil
            # but about 1 cm off (measured on every scene, the same for a scene; not
            # understood: the arm's own moment on a flat face), the hole is a change.
            if len(self.cops) < BASELINE_PROBES:
                cop = np.zeros(3)
            else:
                cop = cop - np.median(np.array(self.cops), axis=0)
            if not self._next(cop):
                return self.fail(f'no hole within {SEARCH_RADIUS_M * 100:.1f} cm', m)
            self.sub, self.t_stage, self.axial = 'lift', m.t, float(m.position @ a)
        if self.sub == 'lift':
            self.axial -= min(MOVE_SPEED * dt, max(self.axial - (self.top - PECK_UP_M), 0.0))
            if float(m.position @ a) < self.top - 0.6 * PECK_UP_M or t > 0.5:
                self.sub, self.t_stage = 'moving', m.t
        elif self.sub == 'moving':
            gap = self.at - self.cursor
            gap -= (gap @ a) * a
            d = float(np.linalg.norm(gap))
            step = MOVE_SPEED * dt
            self.cursor = self.cursor + (gap if d <= step else gap / d * step)
            lag = self.cursor - lateral
            lag = float(np.linalg.norm(lag - (lag @ a) * a))
            if d > step:
                self.t_stage = m.t
            elif lag < AIR_TOL_M or t >= AIR_SETTLE_S:  # in the air it comes to rest
                self.sub, self.t_stage = 'down', m.t
        elif self.sub == 'down':
            if self.pressing(m) > self.limits.contact_n:
                self.top = float(m.position @ a)
                # Relaxed: no lateral spring load held by friction. (Not the orientation:
                # in the air its spring holds the hand against the arm model's own small
                # error, 1-2 mrad; relaxed at the touch-down, the contact would take that
                # moment and the centre of pressure would move about 9 mm.)
                self.cursor = lateral.copy()
                self.sub, self.t_stage = 'press', m.t
                self._integral = 0.0
                return self._force_control(m, self.cursor, self.pressing(m))
            self.axial = min(self.axial + PECK_SPEED * dt, float(m.position @ a) + DESCENT_LEAD_M)
        target = self.cursor - (self.cursor @ a) * a + self.axial * a
        return Command(target, self.q.copy(), np.zeros(3), np.zeros(3))

    def _next(self, cop: np.ndarray) -> bool:
        """The next point to touch down at: against the centre of pressure, or the next
        probe; False when the probes are used up."""
        near_edge = any(
            np.linalg.norm(
                self.cursor - e - ((self.cursor - e) @ self.approach_dir) * self.approach_dir
            )
            < EDGE_M
            for e in self.edges
        )
        if np.linalg.norm(cop) > COP_FEEL_M and not near_edge:
            self.stage = 'centre'
            self.at = self.cursor - unit(cop) * min(
                CENTRE_GAIN * float(np.linalg.norm(cop)), CENTRE_STEP_M
            )
            return True
        self.stage = 'search'
        self.k += 1
        if self.k >= len(self.probes):
            return False
        x, y = self.probes[self.k]
        self.at = self.contact_p + x * self.u + y * self.w
        return True

    def _descend(self, m: Measured) -> Command:
        """Down the axis at DESCENT_SPEED (the target leads the tool along it), no spring
        across it (the hole's walls guide the peg); once the peg pushes on the bottom with
        half the insertion force, or has gone the taught depth, the force is held."""
        a = self.approach_dir
        deeper = float((m.position - self.contact_p) @ a)
        f = self.pressing(m)
        if not math.isfinite(self._stall_t) or deeper > self._stall_d + STALL_M:
            self._stall_t, self._stall_d = m.t, deeper
        stalled = m.t - self._stall_t > STALL_S and f > 0.5 * self.limits.contact_n
        if deeper >= self.depth + DEPTH_OVER_M and f < self.limits.contact_n:
            # Past the taught depth with nothing under it: off the part's edge, not in
            # the hole. Back out and on to the next probe, no longer led by the centre
            # of pressure near here (an edge feels like a hole's rim).
            self.edges.append(m.position - (m.position @ a) * a)
            self.stage, self.sub, self.t_stage = 'back_out', 'lift', m.t
            self.axial = float(m.position @ a)
            return self._back_out(m)
        if f >= 0.5 * self.set_force or stalled or deeper >= self.depth + DEPTH_OVER_M:
            self.stage, self.t_stage = 'bottom', m.t
            self._integral, self.f_contact = 0.0, max(f, 0.0)
            return self._force_control(m, m.position, self.f_contact)
        # Slower near the taught depth: the bottom is hard (the impact grows with speed).
        slow = deeper > self.depth - SLOW_M
        lead = min(DESCENT_SPEED * (m.t - self.t_stage), SLOW_LEAD_M if slow else DESCENT_LEAD_M)
        along = float(m.position @ a) + lead
        target = m.position - (m.position @ a) * a + along * a
        return Command(target, self.q.copy(), np.zeros(3), np.zeros(3))

    def _back_out(self, m: Measured) -> Command:
        a = self.approach_dir
        dt = min(max(m.t - self._t_search, 0.0), 0.05) if math.isfinite(self._t_search) else 0.0
        self._t_search = m.t
        self.axial -= MOVE_SPEED * dt
        lateral = m.position - (m.position @ a) * a
        if float(m.position @ a) < self.top - 0.6 * PECK_UP_M:
            self.cursor = lateral.copy()
            if not self._next(np.zeros(3)):
                return self.fail(f'no hole within {SEARCH_RADIUS_M * 100:.1f} cm', m)
            self.sub, self.t_stage = 'moving', m.t
        return Command(lateral + self.axial * a, self.q.copy(), np.zeros(3), np.zeros(3))

    def step(self, m: Measured) -> Command:
        if (
            not self._trimmed
            and self.phase == APPROACH
            and math.isfinite(self.t0)
            and m.t - self.t0 >= self.limits.tare_s
        ):
            # Standing in the air, the hand sits a little off its target orientation
            # (the spring holds it against the arm model's own error, 1-3 mrad). A flat
            # face pressed on the part would straighten it and the spring's moment would
            # move the centre of pressure (3 mrad x 40 Nm/rad / 4 N: 30 mm): aim off by
            # the error, so that the hand stands at the taught orientation.
            e = rotvec_between(m.orientation, self.q)
            self.q = quat_mul(rotvec_to_quat(e), self.q)
            self._trimmed = True
        return super().step(m)

    def time_allowance(self) -> float:
        return len(self.probes) * PECK_S  # the spiral's probes, each a peck
