"""The skill model: Table I features -> min-max scaling to [0, 1] -> RBF SVM (paper Sec. IV-D).

A model file is an .npz archive without pickles: the training feature matrix, the skill of
every training window and a JSON metadata record (skills, feature names, format version,
hyper-parameters, what it was trained on, model_version). Loading re-fits the Pipeline on
those arrays, deterministically (fixed random_state of the Platt scaling), in well under a
second for a few hundred windows. So a file does not depend on scikit-learn's pickle
format, and retraining on the teacher's corrections is just re-fitting on more rows.

Prediction of one window goes through a numpy evaluation of the fitted SVM (RBF kernel,
one-vs-one decision values, Platt sigmoids, pairwise coupling) so that a label costs tens
of microseconds rather than scikit-learn's per-call overhead; it is checked against the
Pipeline's own `predict_proba` at fit time and the Pipeline is used if they disagree.
"""

from __future__ import annotations

import io
import json
import os
import warnings
from collections.abc import Iterable, Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .features import FEATURE_NAMES, FEATURES_VERSION, N_FEATURES, RESAMPLE_HZ, extract
from .samples import Samples
from .skills import SKILLS, UnknownSkillError, skill_id

FORMAT = 'kroco_ros skill model'
FORMAT_VERSION = 1
#: C values tried by 5-fold cross-validation; the paper found C = 100.
C_GRID: tuple[float, ...] = (1.0, 10.0, 100.0, 1000.0)
DEFAULT_C = 100.0
RANDOM_STATE = 0


class ModelError(Exception):
    """A model file that cannot be used: missing, corrupt or incompatible (one clear line)."""


def default_model_path() -> Path:
    """The shipped default model."""
    return Path(__file__).resolve().parent.parent / 'data' / 'default_model.npz'


@contextmanager
def _quiet():
    # scikit-learn 1.9 deprecates SVC(probability=True) in favour of CalibratedClassifierCV;
    # the paper's (and libsvm's) pairwise-coupled Platt probabilities are what we want.
    with warnings.catch_warnings():
        warnings.filterwarnings(
            'ignore', category=FutureWarning, message='.*(probability|probA_|probB_).*'
        )
        yield


def make_pipeline(
    C: float = DEFAULT_C,
    gamma: str | float = 'scale',
    probability: bool = True,
    with_features: bool = False,
):
    """MinMaxScaler to [0, 1] -> SVC(kernel='rbf', probability=True), as a Pipeline.

    With `with_features`, the Table I extractor is the first step, so the Pipeline takes raw
    windows (for cross-validating on windows directly).
    """
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import MinMaxScaler
    from sklearn.svm import SVC

    steps = [
        ('scale', MinMaxScaler(feature_range=(0.0, 1.0))),
        (
            'svm',
            SVC(kernel='rbf', C=C, gamma=gamma, probability=probability, random_state=RANDOM_STATE),
        ),
    ]
    if with_features:
        from .features import FeatureExtractor

        steps.insert(0, ('features', FeatureExtractor()))
    return Pipeline(steps)


def choose_c(
    Z: np.ndarray, y: np.ndarray, grid: Sequence[float] = C_GRID, folds: int = 5
) -> tuple[float, dict[float, float]]:
    """C by stratified k-fold cross-validation over `grid` (Sec. IV-D). Returns
    (C, {C: mean accuracy}); ties go to the C closest to the paper's 100. Too few windows
    per skill for k folds: the paper's C = 100 and no scores.

    Accuracy is scored by the model's own labelling rule, the most probable class of the
    Platt-scaled SVM: on small training sets its probabilities can disagree badly with the
    SVM's votes at small C (24 windows, C = 1: 21 % against 92 %), so a search on votes alone
    would pick a C the labels then suffer from.
    """
    from sklearn.model_selection import StratifiedKFold

    counts = np.unique(y, return_counts=True)[1]
    k = int(min(folds, counts.min())) if len(counts) > 1 else 0
    if k < 2:
        return DEFAULT_C, {}
    cv = list(StratifiedKFold(n_splits=k, shuffle=True, random_state=RANDOM_STATE).split(Z, y))
    scores = {}
    with _quiet():
        for c in grid:
            right = 0
            for tr, te in cv:
                pipe = make_pipeline(c).fit(Z[tr], y[tr])
                right += int(
                    (pipe.classes_[np.argmax(pipe.predict_proba(Z[te]), 1)] == y[te]).sum()
                )
            scores[float(c)] = right / len(y)
    best = max(scores.values())
    return min(
        (c for c, s in scores.items() if s >= best - 1e-12),
        key=lambda c: abs(np.log10(c / DEFAULT_C)),
    ), scores


class _FastSvm:
    """numpy evaluation of a fitted MinMaxScaler + probability SVC for one feature vector.

    libsvm's probability estimate: one-vs-one decision values d_ij, Platt sigmoids
    r_ij = 1 / (1 + exp(A_ij d_ij + B_ij)) clipped to [1e-7, 1 - 1e-7], and pairwise
    coupling (Wu, Lin and Weng 2004, method 2): min p'Qp subject to sum p = 1, which is a
    (k+1) x (k+1) linear system. libsvm iterates to that optimum; solving it is exact.
    """

    def __init__(self, pipeline):
        scaler, svm = pipeline.named_steps['scale'], pipeline.named_steps['svm']
        self.scale, self.offset = scaler.scale_.copy(), scaler.min_.copy()
        self.sv = svm.support_vectors_.copy()
        self.sv_sq = np.einsum('ij,ij->i', self.sv, self.sv)
        self.gamma = float(svm._gamma)
        k = len(svm.classes_)
        bounds = np.concatenate(([0], np.cumsum(svm.n_support_)))
        pairs = [(i, j) for i in range(k) for j in range(i + 1, k)]
        self.w = np.zeros((len(pairs), len(self.sv)))
        for p, (i, j) in enumerate(pairs):
            self.w[p, bounds[i] : bounds[i + 1]] = svm.dual_coef_[j - 1, bounds[i] : bounds[i + 1]]
            self.w[p, bounds[j] : bounds[j + 1]] = svm.dual_coef_[i, bounds[j] : bounds[j + 1]]
        self.b = svm.intercept_.copy()
        if k == 2:  # scikit-learn flips the binary signs relative to libsvm
            self.w, self.b = -self.w, -self.b
        self.A, self.B = svm.probA_.copy(), svm.probB_.copy()
        self.ii = np.array([i for i, _ in pairs])
        self.jj = np.array([j for _, j in pairs])
        self.k = k

    def predict_proba(self, z: np.ndarray) -> np.ndarray:
        x = z * self.scale + self.offset
        kern = np.exp(-self.gamma * np.maximum(self.sv_sq - 2.0 * (self.sv @ x) + x @ x, 0.0))
        dec = self.w @ kern + self.b
        r = np.clip(1.0 / (1.0 + np.exp(self.A * dec + self.B)), 1e-7, 1.0 - 1e-7)
        R = np.zeros((self.k, self.k))
        R[self.ii, self.jj] = r  # R[i, j]: P(i | i or j)
        R[self.jj, self.ii] = 1.0 - r
        # Q[t, t] = sum_{j != t} R[j, t]^2, Q[t, j] = -R[j, t] R[t, j].
        Q = -R.T * R
        np.fill_diagonal(Q, (R * R).sum(axis=0))
        M = np.ones((self.k + 1, self.k + 1))
        M[: self.k, : self.k] = Q
        M[self.k, self.k] = 0.0
        rhs = np.zeros(self.k + 1)
        rhs[self.k] = 1.0
        p = np.linalg.solve(M, rhs)[: self.k]
        p = np.clip(p, 0.0, None)
        return p / p.sum()


class SkillModel:
    """A trained skill classifier: what the classifier node, training and bag labelling use."""

    def __init__(
        self,
        features: np.ndarray,
        window_skills: Sequence[str],
        *,
        C: float = DEFAULT_C,
        gamma: str | float = 'scale',
        trained_on: str = '',
        model_version: int = 1,
        extra_metadata: dict | None = None,
    ):
        Z = np.asarray(features, dtype=np.float64)
        if Z.ndim != 2 or Z.shape[1] != N_FEATURES:
            raise ValueError(f'training features must be (n, {N_FEATURES}), got {Z.shape}')
        labels = [skill_id(s) for s in window_skills]
        if len(labels) != len(Z):
            raise ValueError(f'{len(Z)} feature rows but {len(labels)} skills')
        if len(Z) == 0:
            raise ValueError('no training windows')
        if not np.isfinite(Z).all():
            raise ValueError('training features contain NaN or infinite values')
        self._Z = Z
        self._labels = labels
        self._y = np.array([SKILLS.index(s) for s in labels], dtype=np.int64)
        self.C = float(C)
        self.gamma = gamma
        self.trained_on = str(trained_on)
        self.model_version = int(model_version)
        self.extra_metadata = dict(extra_metadata or {})
        classes = np.unique(self._y)  # sorted class ids = SKILLS order
        self.skills: list[str] = [SKILLS[i] for i in classes]
        self.feature_names: list[str] = list(FEATURE_NAMES)
        self.pipeline = None
        self._fast: _FastSvm | None = None
        if len(classes) > 1:
            self.pipeline = make_pipeline(self.C, gamma)
            with _quiet():
                self.pipeline.fit(Z, self._y)
            self._fast = self._checked_fast_path()

    # -- construction -------------------------------------------------------------------
    @classmethod
    def train(
        cls,
        features: np.ndarray,
        window_skills: Sequence[str],
        trained_on: str = '',
        C: float | None = None,
        extra_metadata: dict | None = None,
    ) -> SkillModel:
        """Train a new model; C by 5-fold cross-validation over C_GRID unless given."""
        meta = dict(extra_metadata or {})
        if C is None:
            y = np.array([SKILLS.index(skill_id(s)) for s in window_skills])
            C, scores = choose_c(np.asarray(features, dtype=np.float64), y)
            meta['c_search'] = {
                'grid': list(C_GRID),
                'cv_accuracy': {str(k): v for k, v in scores.items()},
            }
        return cls(features, window_skills, C=C, trained_on=trained_on, extra_metadata=meta)

    def retrained(
        self, extra_windows_features: np.ndarray, extra_skills: Sequence[str]
    ) -> SkillModel:
        """A new model trained on this model's training set plus k extra (k, 30) feature rows
        with their skills (the teacher's corrections); model_version + 1. A skill the model
        did not know yet becomes a new class. The same C is kept (no new search), so a
        retraining costs one fit."""
        extra = (
            np.asarray(extra_windows_features, dtype=np.float64).reshape(-1, N_FEATURES)
            if np.size(extra_windows_features)
            else np.empty((0, N_FEATURES))
        )
        extra_skills = list(extra_skills)
        if len(extra) != len(extra_skills):
            raise ValueError(f'{len(extra)} extra feature rows but {len(extra_skills)} skills')
        n_extra = len(extra) + int(self.extra_metadata.get('n_corrections', 0))
        meta = dict(self.extra_metadata, n_corrections=n_extra)
        base = self.trained_on.split(' + ')[0]
        return SkillModel(
            np.vstack([self._Z, extra]),
            self._labels + extra_skills,
            C=self.C,
            gamma=self.gamma,
            model_version=self.model_version + 1,
            trained_on=f'{base} + {n_extra} corrections',
            extra_metadata=meta,
        )

    # -- use ----------------------------------------------------------------------------
    @property
    def n_training_windows(self) -> int:
        return len(self._Z)

    @property
    def training_features(self) -> np.ndarray:
        return self._Z.copy()

    @property
    def training_skills(self) -> list[str]:
        return list(self._labels)

    def features(self, window: Samples) -> np.ndarray:
        """Table I features (30,) of one window; ValueError if it is too short to measure."""
        return extract(window)

    def predict(self, window: Samples) -> tuple[str, np.ndarray]:
        """(skill, probabilities over `skills`) of one contact window."""
        return self.predict_features(extract(window))

    def predict_features(self, z: np.ndarray) -> tuple[str, np.ndarray]:
        """(skill, probabilities over `skills`) of one feature vector. The skill is the most
        probable one, so it always agrees with the confidence reported beside it."""
        z = np.asarray(z, dtype=np.float64)
        if z.shape != (N_FEATURES,):
            raise ValueError(f'a feature vector has shape ({N_FEATURES},), got {z.shape}')
        if self.pipeline is None:
            return self.skills[0], np.ones(1)
        probs = (
            self._fast.predict_proba(z)
            if self._fast is not None
            else self.predict_proba(z[None, :])[0]
        )
        return self.skills[int(np.argmax(probs))], probs

    def predict_proba(self, Z: np.ndarray) -> np.ndarray:
        """Probabilities (n, len(skills)) for a feature matrix, through the Pipeline."""
        Z = np.asarray(Z, dtype=np.float64).reshape(-1, N_FEATURES)
        if self.pipeline is None:
            return np.ones((len(Z), 1))
        with _quiet():
            return self.pipeline.predict_proba(Z)

    def predict_many(self, Z: np.ndarray) -> list[str]:
        return [self.skills[i] for i in np.argmax(self.predict_proba(Z), axis=1)]

    def _checked_fast_path(self) -> _FastSvm | None:
        try:
            with _quiet():
                fast = _FastSvm(self.pipeline)
            rows = self._Z[:: max(1, len(self._Z) // 16)][:16]
            ref = self.predict_proba(rows)
            got = np.array([fast.predict_proba(r) for r in rows])
        except Exception:  # an SVC without the attributes we read
            return None
        return fast if np.allclose(got, ref, atol=2e-2) else None

    # -- files --------------------------------------------------------------------------
    def metadata(self) -> dict:
        from .. import __version__

        return {
            'format': FORMAT,
            'format_version': FORMAT_VERSION,
            'kroco_ros_version': __version__,
            'features_version': FEATURES_VERSION,
            'resample_hz': RESAMPLE_HZ,
            'feature_names': self.feature_names,
            'skills': self.skills,
            'trained_on': self.trained_on,
            'n_training_windows': self.n_training_windows,
            'model_version': self.model_version,
            'hyperparameters': {
                'scaler': 'MinMaxScaler(0, 1)',
                'kernel': 'rbf',
                'C': self.C,
                'gamma': self.gamma,
                'probability': True,
                'random_state': RANDOM_STATE,
            },
            'sklearn_version': _sklearn_version(),
            **{k: v for k, v in self.extra_metadata.items() if k not in _RESERVED},
        }

    def save(self, path: str | os.PathLike) -> Path:
        """Write the model atomically: `path` holds the old file or the complete new one."""
        from .atomic import atomic_path

        path = Path(path)
        buf = io.BytesIO()
        np.savez_compressed(
            buf,
            metadata=np.array(json.dumps(self.metadata(), indent=1)),
            features=self._Z,
            skills=np.array(self._labels, dtype='U32'),
        )
        with atomic_path(path) as tmp:
            tmp.write_bytes(buf.getvalue())
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> SkillModel:
        """Read and re-fit a saved model; ModelError (one line) if missing/corrupt/incompatible."""
        path = Path(path)
        if not path.exists():
            raise ModelError(f'{path}: no such model file')
        if path.is_dir():
            raise ModelError(f'{path}: is a directory, not a model file')
        try:
            with np.load(path, allow_pickle=False) as npz:
                arrays = {k: npz[k] for k in ('metadata', 'features', 'skills') if k in npz.files}
        except Exception as e:  # zipfile.BadZipFile, ValueError, OSError, EOFError, ...
            raise ModelError(
                f'{path}: not a kroco_ros model file or corrupt ({type(e).__name__}: {e})'
            ) from None
        missing = {'metadata', 'features', 'skills'} - set(arrays)
        if missing:
            raise ModelError(
                f'{path}: not a kroco_ros model file (missing {", ".join(sorted(missing))})'
            )
        try:
            meta = json.loads(str(arrays['metadata']))
        except (ValueError, TypeError, RecursionError) as e:  # RecursionError: [[[[...
            raise ModelError(f'{path}: corrupt metadata ({e})') from None
        meta = _check_compatible(path, meta)
        Z, labels = arrays['features'], arrays['skills']
        if Z.dtype.kind not in 'fiu' or labels.dtype.kind not in 'US' or labels.ndim != 1:
            raise ModelError(
                f'{path}: corrupt: features of type {Z.dtype} and skills of type '
                f'{labels.dtype} {labels.shape} (expected numbers and a list of names)'
            )
        labels = [str(s) for s in labels.tolist()]
        if Z.ndim != 2 or Z.shape[1] != N_FEATURES or len(Z) != len(labels) or len(Z) == 0:
            raise ModelError(
                f'{path}: corrupt: features of shape {Z.shape} for {len(labels)} skills'
            )
        if int(meta.get('n_training_windows', len(Z))) != len(Z):
            raise ModelError(
                f'{path}: corrupt: metadata says {meta["n_training_windows"]} '
                f'training windows, file holds {len(Z)}'
            )
        if not np.isfinite(Z).all():
            raise ModelError(f'{path}: corrupt: training features contain NaN or infinite values')
        hp = meta.get('hyperparameters', {})
        try:
            model = cls(
                Z,
                labels,
                C=float(hp.get('C', DEFAULT_C)),
                gamma=hp.get('gamma', 'scale'),
                trained_on=str(meta.get('trained_on', '')),
                model_version=int(meta.get('model_version', 1)),
                extra_metadata={k: v for k, v in meta.items() if k not in _RESERVED},
            )
        except UnknownSkillError as e:
            raise ModelError(f'{path}: incompatible: {e}') from None
        except ValueError as e:
            raise ModelError(f'{path}: corrupt: {e}') from None
        if 'skills' in meta and list(meta['skills']) != model.skills:
            raise ModelError(
                f'{path}: corrupt: metadata skills {meta["skills"]} do not match '
                f'the training windows {model.skills}'
            )
        return model


_RESERVED = {
    'format',
    'format_version',
    'kroco_ros_version',
    'features_version',
    'resample_hz',
    'feature_names',
    'skills',
    'trained_on',
    'n_training_windows',
    'model_version',
    'hyperparameters',
    'sklearn_version',
}


def _check_compatible(path: Path, meta: dict) -> dict:
    """The metadata record with every field checked by its table (core/validation.py)."""
    from .validation import FieldError, check_record, model_metadata_fields

    if not isinstance(meta, dict):
        raise ModelError(f'{path}: corrupt metadata (not a JSON record)')
    try:
        return check_record(meta, model_metadata_fields())
    except FieldError as e:
        raise ModelError(f'{path}: metadata {e}') from None


def _sklearn_version() -> str:
    import sklearn

    return sklearn.__version__


def train_on_windows(
    windows: Iterable[Samples], skills: Sequence[str], trained_on: str = '', C: float | None = None
) -> SkillModel:
    """Convenience: extract features of raw windows and train."""
    from .features import extract_many

    return SkillModel.train(extract_many(list(windows)), skills, trained_on=trained_on, C=C)
