"""The learned force policy: conditioning -> selected torques -> HMM-weighted GMR -> joint
velocities (force-domain LfD paper, Secs. 2-5), trained on demonstrations, saved like the
skill model (an .npz of arrays plus a JSON metadata record, no pickles).
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..atomic import atomic_path
from ..conditioning import LowPassFilter, Payload, PayloadError
from .hmm import GaussianHMM, OnlineGMR, fit_hmm, state_loglik
from .limits import limit_velocity
from .payload import PayloadCompensator, tared
from .ranking import WRENCH_NAMES

FORMAT = 'kroco_ros force policy'
FORMAT_VERSION = 1


class PolicyError(Exception):
    """A policy file that cannot be used (one clear line)."""


@dataclass
class Demonstration:
    """What a demonstration recorded, per sample (base frame, moments about the sensor)."""

    t: np.ndarray  # (n,) [s]
    wrench: np.ndarray  # (n, 6) raw
    pose: np.ndarray  # (n, 7) sensor position, orientation x y z w
    joint_position: np.ndarray  # (n, J)
    command: np.ndarray  # (n, J) joint velocity commands
    tare: np.ndarray | None  # (6,) the reading with the payload alone at rest, at pose[0];
    # None: the sensor was zeroed with nothing mounted (bias 0)


@dataclass
class Conditioning:
    """Gravity and bias (`conditioning.Payload`), the payload's inertia, the graph's low-pass."""

    payload: Payload
    inertia: np.ndarray  # (3, 3) about the centre of mass, tool frame [kg m^2]
    cutoff_hz: float = 5.0
    rate_hz: float = 120.0
    dynamic: bool = True

    def stream(self, tare, orientation) -> ConditionStream:
        return ConditionStream(self, tare, orientation)

    def apply(self, demo: Demonstration) -> np.ndarray:
        """(n, 6) conditioned wrench of a whole demonstration."""
        s = self.stream(demo.tare, demo.pose[0, 3:])
        return np.array([s(t, w, p) for t, w, p in zip(demo.t, demo.wrench, demo.pose)])

    def to_json(self) -> dict:
        return {
            'payload': self.payload.to_dict(),
            'inertia': [[float(v) for v in row] for row in self.inertia],
            'cutoff_hz': self.cutoff_hz,
            'rate_hz': self.rate_hz,
            'dynamic': self.dynamic,
        }

    @staticmethod
    def from_json(d: dict) -> Conditioning:
        return Conditioning(
            Payload.from_dict(d['payload']),
            np.array(d['inertia'], dtype=float).reshape(3, 3),
            float(d['cutoff_hz']),
            float(d['rate_hz']),
            bool(d['dynamic']),
        )


class ConditionStream:
    """Payload compensation (weight, bias from the tare, inertia), then the low-pass."""

    def __init__(self, cond: Conditioning, tare, orientation):
        payload = cond.payload
        if tare is not None:  # None: the payload's own bias (a calibrated or zeroed sensor)
            payload = tared(payload, tare[:3], tare[3:], orientation)
        self.comp = PayloadCompensator(payload, cond.inertia, dynamic=cond.dynamic)
        self.lp = LowPassFilter(cond.cutoff_hz, cond.rate_hz)

    def reset(self) -> None:
        """A new stream from the next sample: differences and filter afresh, the bias kept."""
        self.comp.reset()
        self.lp.reset()

    def __call__(self, t: float, wrench, pose) -> np.ndarray:
        f, m = self.comp(round(t * 1e9), wrench[:3], wrench[3:], pose[3:], pose[:3])
        return self.lp.step(np.concatenate([f, m]), t)


@dataclass
class ForcePolicy:
    hmm: GaussianHMM
    inputs: tuple[str, ...]  # wrench components, e.g. ('torque.x', 'torque.y')
    joints: tuple[int, ...]  # the joints it commands (indices into the arm's joints)
    n_joints: int
    conditioning: Conditioning
    velocity_limit: float
    acceleration_limit: float
    #: an input whose best state log-density is below this does not fit the model
    min_loglik: float
    meta: dict = field(default_factory=dict)

    @property
    def input_index(self) -> list[int]:
        return [WRENCH_NAMES.index(n) for n in self.inputs]

    # ------------------------------------------------------------------ files
    def save(self, path: str | Path) -> None:
        meta = {
            'format': FORMAT,
            'format_version': FORMAT_VERSION,
            'inputs': list(self.inputs),
            'joints': list(self.joints),
            'n_joints': self.n_joints,
            'conditioning': self.conditioning.to_json(),
            'velocity_limit': self.velocity_limit,
            'acceleration_limit': self.acceleration_limit,
            'min_loglik': self.min_loglik,
            **self.meta,
        }
        buf = io.BytesIO()
        np.savez(
            buf,
            pi=self.hmm.pi,
            A=self.hmm.A,
            means=self.hmm.means,
            covs=self.hmm.covs,
            meta=np.array(json.dumps(meta)),
        )
        with atomic_path(path) as tmp:  # never a half-written model
            tmp.write_bytes(buf.getvalue())

    @staticmethod
    def load(path: str | Path) -> ForcePolicy:
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z['meta']))
                arrays = {k: z[k] for k in ('pi', 'A', 'means', 'covs')}
        except FileNotFoundError:
            raise PolicyError(f'{path}: no such file') from None
        except (OSError, ValueError, KeyError) as e:
            raise PolicyError(f'{path}: not a force policy file ({type(e).__name__})') from None
        if meta.get('format') != FORMAT or meta.get('format_version') != FORMAT_VERSION:
            raise PolicyError(f'{path}: not a {FORMAT} version {FORMAT_VERSION} file')
        try:
            conditioning = Conditioning.from_json(meta['conditioning'])
        except (PayloadError, KeyError, TypeError, ValueError) as e:
            raise PolicyError(f'{path}: bad conditioning record ({e})') from None
        keys = (
            'inputs',
            'joints',
            'n_joints',
            'conditioning',
            'velocity_limit',
            'acceleration_limit',
            'min_loglik',
        )
        rest = {k: v for k, v in meta.items() if k not in (*keys, 'format', 'format_version')}
        policy = ForcePolicy(
            hmm=GaussianHMM(**arrays),
            inputs=tuple(meta['inputs']),
            joints=tuple(int(j) for j in meta['joints']),
            n_joints=int(meta['n_joints']),
            conditioning=conditioning,
            velocity_limit=float(meta['velocity_limit']),
            acceleration_limit=float(meta['acceleration_limit']),
            min_loglik=float(meta['min_loglik']),
            meta=rest,
        )
        n, d = policy.hmm.means.shape
        if d != len(policy.inputs) + len(policy.joints) or any(
            k not in WRENCH_NAMES for k in policy.inputs
        ):
            raise PolicyError(f'{path}: inputs and joints do not match the model ({n}x{d})')
        return policy


def train(
    demos: list[Demonstration],
    conditioning: Conditioning,
    inputs: tuple[str, ...] | int,
    joints: tuple[int, ...],
    n_states: int | range = 4,
    velocity_limit: float = 0.8,
    acceleration_limit: float = 6.0,
    seed: int = 0,
) -> ForcePolicy:
    """Fit the ergodic HMM with Baum-Welch on (selected wrench components, joint velocity
    commands). `inputs` as names, or a number k: the top k by mutual information while the
    teacher acts; `n_states` a number, or candidates to choose from by BIC (selection.py).
    What was chosen, and the scores it was chosen by, go into the policy's metadata."""
    from .selection import choose_states, rank_while_acting, top_inputs

    conditioned = [conditioning.apply(d) for d in demos]
    chosen: dict = {}
    if isinstance(inputs, int):
        mi = rank_while_acting(conditioned, demos)
        inputs = top_inputs(mi, inputs)
        chosen['input_ranking'] = mi
    idx = [WRENCH_NAMES.index(n) for n in inputs]
    seqs = [np.hstack([c[:, idx], d.command[:, list(joints)]]) for c, d in zip(conditioned, demos)]
    if not isinstance(n_states, int):
        n_states, chosen['states_bic'] = choose_states(seqs, n_states, seed=seed)
    hmm, history = fit_hmm(seqs, n_states, seed=seed)
    n_in = len(inputs)
    # The fit threshold: well below the least likely training input (a margin of 10 nats,
    # e^-10 of its density), so that only inputs unlike any demonstration are refused.
    best = np.concatenate(
        [
            np.max(
                state_loglik(s[:, :n_in], hmm.means[:, :n_in], hmm.covs[:, :n_in, :n_in]), axis=1
            )
            for s in seqs
        ]
    )
    return ForcePolicy(
        hmm=hmm,
        inputs=tuple(inputs),
        joints=tuple(joints),
        n_joints=demos[0].command.shape[1],
        conditioning=conditioning,
        velocity_limit=velocity_limit,
        acceleration_limit=acceleration_limit,
        min_loglik=float(np.min(best) - 10.0),
        meta={
            'wrench_frame': 'base',
            'demonstrations': len(demos),
            'samples': int(sum(len(s) for s in seqs)),
            'n_states': n_states,
            **chosen,
            'baum_welch_iterations': len(history),
            'loglik': history[-1],
        },
    )


class PolicyRunner:
    """The policy online: raw wrench and sensor pose in, limited joint velocities out.

    It commands zero (and says why in `reason`) while the input is NaN or does not fit the
    model, and resumes on valid input; the forward variable restarts after such a gap.
    `replace_input(t, x) -> x'`, if given, replaces the conditioned input before the model
    sees it (the blind baselines of the evaluation: zeros, or another run's recording).
    """

    def __init__(self, policy: ForcePolicy, tare=None, orientation=None, replace_input=None):
        self.policy = policy
        self.replace_input = replace_input
        tare = None if tare is None else np.asarray(tare, float)
        self.cond = policy.conditioning.stream(tare, orientation)
        self.cond_last: np.ndarray | None = None  # the last conditioned wrench
        self.gmr = OnlineGMR(policy.hmm, len(policy.inputs))
        self.idx = policy.input_index
        self.out = np.zeros(policy.n_joints)
        self.reason = ''
        self._t: float | None = None

    def step(self, t: float, wrench, pose) -> np.ndarray:
        p = self.policy
        # The acceleration limit bounds the change from one command to the next, as the
        # arm executes them: by at most one nominal period's worth, whatever the stamps
        # do. A gap (a loaded machine, a late start) must not allow a jump; a repeated or
        # earlier stamp allows no change (and the next counts from it).
        period = 1.0 / p.conditioning.rate_hz
        dt = period if self._t is None else min(max(t - self._t, 0.0), period)
        self._t = t
        want = np.zeros(p.n_joints)
        wrench, pose = np.asarray(wrench, float), np.asarray(pose, float)
        if not (np.all(np.isfinite(wrench)) and np.all(np.isfinite(pose))):
            self.reason = 'the wrench or pose is not finite'
            self.gmr.reset()
        else:
            self.cond_last = self.cond(t, wrench, pose)
            x = self.cond_last[self.idx]
            if self.replace_input is not None:
                x = np.asarray(self.replace_input(t, x), float)
            if np.max(self.gmr.input_loglik(x)) < p.min_loglik:
                self.reason = f'the input {np.round(x, 4).tolist()} fits no state of the model'
                self.gmr.reset()
            else:
                v, _ = self.gmr.step(x)
                if v is None:
                    self.reason = 'the input fits no state of the model'
                    self.gmr.reset()
                else:
                    self.reason = ''
                    want[list(p.joints)] = v
        self.out = limit_velocity(self.out, want, p.velocity_limit, p.acceleration_limit, dt)
        return self.out


def warm_up(policy: ForcePolicy) -> None:
    """Run `policy`'s online code once on a made-up sample and forget it, so that a node's
    first real sample does not pay for what the first call does once: the low-pass filter's
    design imports scipy.signal, 0.7-0.9 s here. Measured live (issue 24 item 7): paid on
    the first wrench, it held kroco-policy up while the driver's clock ran, every run lost
    that long before the arm moved, and the queued wrenches then came out as a burst of
    stale commands."""
    runner = PolicyRunner(policy, None, np.array([0.0, 0.0, 0.0, 1.0]))
    pose = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    runner.step(0.0, np.zeros(6), pose)
    runner.gmr.step(policy.hmm.means[0, : len(policy.inputs)])  # eq. 2 too, whatever fits


# ------------------------------------------------------------------ demonstration files
DEMOS_FORMAT = 'kroco_ros force demonstrations'
_DEMO_ARRAYS = ('t', 'wrench', 'pose', 'joint_position', 'command')


def write_demonstrations(
    path: str | Path, demos: list[Demonstration], attrs=None, meta: dict | None = None
) -> None:
    """HDF5: /demos/<i>/{t, wrench, pose, joint_position, command} with attribute `tare`
    (and any per-demonstration attributes given); `meta` (JSON: the payload, the sample
    rate, the joint names) as the root attribute `meta`. Written atomically."""
    import h5py

    with atomic_path(path) as tmp, h5py.File(tmp, 'w') as f:
        f.attrs['format'] = DEMOS_FORMAT
        f.attrs['meta'] = json.dumps(meta or {})
        g = f.create_group('demos')
        for i, d in enumerate(demos):
            e = g.create_group(str(i))
            for k in _DEMO_ARRAYS:
                e.create_dataset(k, data=np.asarray(getattr(d, k), dtype=float))
            e.attrs['tare'] = np.asarray(d.tare, dtype=float)
            for k, v in (attrs[i] if attrs else {}).items():
                e.attrs[k] = v


def read_demonstrations(path: str | Path) -> tuple[list[Demonstration], list[dict], dict]:
    """(demonstrations, their attributes, the file's meta) of a file written by
    `write_demonstrations` (PolicyError if it is not one)."""
    import h5py

    try:
        with h5py.File(path, 'r') as f:
            if f.attrs.get('format') != DEMOS_FORMAT or 'demos' not in f:
                raise PolicyError(f'{path}: not a {DEMOS_FORMAT} file')
            meta = json.loads(f.attrs.get('meta', '{}'))
            demos, attrs = [], []
            for key in sorted(f['demos'], key=int):
                e = f['demos'][key]
                arrays = {k: np.asarray(e[k], dtype=float) for k in _DEMO_ARRAYS}
                n = len(arrays['t'])
                if n < 2 or any(len(v) != n for v in arrays.values()):
                    raise PolicyError(f'{path}: /demos/{key}: arrays of different lengths')
                tare = np.asarray(e.attrs['tare'], float)
                demos.append(Demonstration(**arrays, tare=None if np.isnan(tare).any() else tare))
                attrs.append({k: e.attrs[k] for k in e.attrs if k != 'tare'})
    except FileNotFoundError:
        raise PolicyError(f'{path}: no such file') from None
    except (OSError, KeyError, ValueError) as e:
        raise PolicyError(f'{path}: unreadable ({e})') from None
    if not demos:
        raise PolicyError(f'{path}: no demonstrations')
    return demos, attrs, meta
