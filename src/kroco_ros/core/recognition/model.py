"""The skill model: Table I features -> min-max scaling to [0, 1] -> RBF SVM (paper Sec. IV-D).

`SkillModel` is what the classifier node, training and bag labelling use: a scikit-learn
estimator on (n, 33) feature matrices, and `label(window)`, a contact window's skill,
probabilities, novelty and unfamiliar flag (`WindowLabel`). It is built from the pieces
beside it: the SVM with Platt-calibrated probabilities and the choice of C (svm.py,
calibration.py), the numpy evaluation of one window (fast_svm.py), the novelty measure
(novelty.py) and the model file (model_file.py), which holds the training windows so that
loading re-fits the model on them.

Prediction of one window goes through the numpy evaluation of the fitted SVM (RBF kernel,
one-vs-one decision values, Platt sigmoids, pairwise coupling) so that a label costs tens
of microseconds rather than scikit-learn's per-call overhead; it is checked against the
Pipeline's own `predict_proba` at fit time and the Pipeline is used if they disagree.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin

from ..samples import Samples
from ..skills import SKILLS, UnknownSkillError, skill_id
from . import model_file
from .fast_svm import FastSvm
from .features import FEATURE_NAMES, FEATURES_VERSION, N_FEATURES, RESAMPLE_HZ, extract
from .model_file import FORMAT, FORMAT_VERSION, RESERVED_FIELDS, ModelError
from .novelty import UNFAMILIAR_ABOVE, Novelty
from .prefix import Prefixes
from .svm import (
    C_GRID,
    CALIBRATION_FOLDS,
    DEFAULT_C,
    RANDOM_STATE,
    c_search,
    make_pipeline,
    quiet_small_folds,
)


def default_model_path() -> Path:
    """The shipped default model (in the package's data/ folder)."""
    return Path(__file__).resolve().parents[2] / 'data' / 'default_model.npz'


@dataclass(frozen=True)
class WindowLabel:
    """The model's verdict on one window. `confidence` is the calibrated probability of
    `skill` among the skills the model knows; it is not lowered for an unfamiliar window
    (the probabilities answer "which known skill is it most like", `unfamiliar` answers
    "is it like any of them"; docs/recognition.md)."""

    skill: str
    probabilities: np.ndarray
    confidence: float
    novelty: float
    unfamiliar: bool
    features: np.ndarray  # the window's features (33,), kept for a correction


class SkillModel(ClassifierMixin, BaseEstimator):
    """The skill classifier the classifier node, training and bag labelling use, as a
    scikit-learn estimator: parameters in `__init__`, learning in `fit(X, y)`, batch
    `predict` / `predict_proba` on (n, 33) feature matrices (Table I and three more), and what was learned
    in attributes ending in `_`. `label(window)` is the one window-level call: a contact
    window's skill, probabilities, novelty and unfamiliar flag (a SkillLabel's content).

    Parameters:
        C: the SVM's C; None chooses it at fit by cross-validation over C_GRID (Sec.
            IV-D, `svm.choose_c`): 5 folds, fewer if a skill has fewer windows; DEFAULT_C,
            the paper's 100, if a skill has a single window or the model only one skill.
        gamma: the RBF kernel's gamma, as SVC takes it ('scale': 1 / (30 var(X))).
        trained_on, model_version, extra_metadata: what the model file records about
            where the model came from; `fit` learns nothing from them.

    Learned (by `fit`, or `load`, which re-fits on the file's windows):
        classes_: the skills (an object array of str), in KROCO order; predict_proba's columns.
        C_: the C used (the chosen one when C is None); c_search_: that search's
            {'grid', 'cv_accuracy'}, or None when C was given.
        pipeline_: MinMaxScaler -> PlattSVC (None for a model of one skill);
            scaler_: the fitted MinMaxScaler; novelty_: the `Novelty` measure;
            fast_path_: the numpy evaluation of one row (`FastSvm`), None where it
            does not reproduce the Pipeline.
        training_features_ (n, 33, read-only), training_skills_ (n names),
        n_training_windows_, n_features_in_ (33).
    """

    #: The Table I feature names, the columns of every X this model takes.
    feature_names: tuple[str, ...] = tuple(FEATURE_NAMES)

    def __init__(
        self,
        C: float | None = None,
        gamma: str | float = 'scale',
        trained_on: str = '',
        model_version: int = 1,
        extra_metadata: dict | None = None,
    ):
        self.C = C
        self.gamma = gamma
        self.trained_on = trained_on
        self.model_version = model_version
        self.extra_metadata = extra_metadata

    # -- learning -----------------------------------------------------------------------
    def fit(self, X, y, groups=None) -> SkillModel:
        """Learn from training windows: X (n, 33) features, y their n skills, and
        optionally the group of each (kept for held-out-group calibration, in the file)."""
        Z = np.array(X, dtype=np.float64)  # a copy: the model keeps its training rows
        if Z.ndim != 2 or Z.shape[1] != N_FEATURES:
            raise ValueError(f'training features must be (n, {N_FEATURES}), got {Z.shape}')
        labels = [skill_id(s) for s in y]
        if len(labels) != len(Z):
            raise ValueError(f'{len(Z)} feature rows but {len(labels)} skills')
        if len(Z) == 0:
            raise ValueError('no training windows')
        if not np.isfinite(Z).all():
            raise ValueError('training features contain NaN or infinite values')
        ids = np.array([SKILLS.index(s) for s in labels], dtype=np.int64)
        classes = np.unique(ids)  # sorted class ids = SKILLS order
        oof = None
        self.c_search_: dict[str, Any] | None = None
        if self.C is None:
            C, scores, oof = c_search(Z, ids, C_GRID, 5)
            self.c_search_ = {
                'grid': list(C_GRID),
                'cv_accuracy': {str(k): v for k, v in scores.items()},
            }
        else:
            C = float(self.C)
        self.C_ = float(C)
        self.classes_ = np.array([SKILLS[i] for i in classes], dtype=object)  # of str
        self.n_features_in_ = N_FEATURES
        Z.setflags(write=False)
        self.training_features_ = Z
        self.training_skills_ = labels
        self.training_groups_ = None if groups is None else [str(g) for g in groups]
        self.prefixes_: Prefixes | None = None  # early recognition's (kroco train sets it)
        if self.training_groups_ is not None and len(self.training_groups_) != len(labels):
            raise ValueError(f'{len(labels)} training windows but {len(groups)} groups')
        self.n_training_windows_ = len(Z)
        self.pipeline_ = None
        self.fast_path_: FastSvm | None = None
        if len(classes) > 1:
            self.pipeline_ = make_pipeline(self.C_, self.gamma)
            with quiet_small_folds():
                self.pipeline_.fit(Z, ids, svm__oof_decision=oof)
            self.fast_path_ = self._checked_fast_path()
            self.scaler_ = self.pipeline_.named_steps['scale']
        else:
            from sklearn.preprocessing import MinMaxScaler

            self.scaler_ = MinMaxScaler().fit(Z)
        self.novelty_ = Novelty(
            Z * self.scaler_.scale_ + self.scaler_.min_, ids, list(self.classes_)
        )
        return self

    def retrained(
        self,
        extra_windows_features: np.ndarray,
        extra_skills: Sequence[str],
        extra_prefixes: tuple[np.ndarray, Sequence[str]] | None = None,
        standby: SkillModel | Prefixes | None = None,
    ) -> SkillModel:
        """A new model trained on this model's training set plus k extra (k, 33) feature rows
        with their skills (the teacher's corrections); model_version + 1. A skill the model
        did not know yet becomes a new class. The same C is kept (no new search), so a
        retraining costs one fit. `extra_prefixes`, the corrections' prefix rows with their
        skills (store_prefixes.py), join this model's prefixes, their model not fitted here
        (prefix_model, later: prefix_refit.py) and `standby` labelling open windows till
        then; without any, the new model shares this one's prefixes and their model."""
        extra = (
            np.asarray(extra_windows_features, dtype=np.float64).reshape(-1, N_FEATURES)
            if np.size(extra_windows_features)
            else np.empty((0, N_FEATURES))
        )
        extra_skills = list(extra_skills)
        if len(extra) != len(extra_skills):
            raise ValueError(f'{len(extra)} extra feature rows but {len(extra_skills)} skills')
        provenance = self._extra_metadata()
        n_extra = len(extra) + int(provenance.get('n_corrections', 0))
        base = self.trained_on.split(' + ')[0]
        return (
            SkillModel(
                C=self.C_,
                gamma=self.gamma,
                model_version=self.model_version + 1,
                trained_on=f'{base} + {n_extra} corrections',
                extra_metadata=dict(provenance, n_corrections=n_extra),
            )
            .fit(
                np.vstack([self.training_features_, extra]),
                self.training_skills_ + extra_skills,
                None
                if self.training_groups_ is None
                else self.training_groups_ + ['correction'] * len(extra_skills),
            )
            ._with_prefixes(
                self.prefixes_
                if self.prefixes_ is None or extra_prefixes is None
                else self.prefixes_.with_rows(*extra_prefixes, standby)
            )
        )

    def _with_prefixes(self, prefixes: Prefixes | None) -> SkillModel:
        """This model with early recognition's prefixes (a retraining keeps the same ones,
        and so their fitted model)."""
        self.prefixes_ = prefixes
        return self

    def prefix_model(self) -> SkillModel | None:
        """The model of open windows (core/recognition/prefix.py), fitted here on first
        call with this model's C (a second or two: call it off the labelling path); None
        when the file holds no prefixes."""
        p = self.prefixes_
        if p is None:
            return None
        if p.fitted is None:
            p.fitted = SkillModel(C=self.C_, gamma=self.gamma).fit(p.features, p.skills)
            p.standby = None  # after `fitted` is set (Prefixes.current)
        return p.fitted

    def prefix_labeller(self) -> SkillModel | None:
        """The prefix model labelling this model's open windows now (fitted, or the
        standby of a retraining till then); None when there is none yet."""
        return None if self.prefixes_ is None else self.prefixes_.current()

    def label_prefix(self, window: Samples) -> tuple[WindowLabel, list[str], float] | None:
        """The provisional label of an open window's samples so far, by the prefix model,
        its skills, and how far into a typical window of that skill it is; None when there
        are no prefixes or no model of them is fitted yet (prefix_model). ValueError if the
        samples are too short to measure."""
        prefixes = self.prefixes_
        m = None if prefixes is None else prefixes.current()
        if m is None or prefixes is None:
            return None
        verdict = m.label(window)
        return verdict, list(m.classes_), prefixes.progress(verdict.skill, window.duration)

    @property
    def ask_below(self) -> float:
        """The confidence under which a label is a question to the teacher (`kroco train`
        chooses it on held-out groups, core/recognition/training.py ask_threshold; 0 when
        the model file has none)."""
        return float(self._extra_metadata().get('ask_below', 0.0))

    # -- use ----------------------------------------------------------------------------
    def predict_proba(self, X) -> np.ndarray:
        """Probabilities (n, len(classes_)) of the feature rows X (n, 33). One row takes the
        numpy path (tens of microseconds), more rows the Pipeline: the same numbers."""
        return self._proba(self._rows(X))

    def predict(self, X) -> np.ndarray:
        """The most probable skill of each feature row (n,): the label always agrees with the
        probabilities (and the confidence) reported beside it."""
        probs = self.predict_proba(X)  # first: NotFittedError before classes_ is read
        return self.classes_[np.argmax(probs, axis=1)]

    def novelty(self, X) -> np.ndarray:
        """How unlike the training windows each feature row of X (n, 33) is: (n,), >= 0;
        0 for a row inside the feature ranges of some skill's training windows, 1 as far
        outside a skill's ranges as its least typical training windows lie outside those
        of the others (`Novelty`). A window with novelty above 1 (`UNFAMILIAR_ABOVE`) is
        unfamiliar: ask the teacher."""
        return self._novelty(self._rows(X, 'have no novelty'))

    def label(self, window: Samples) -> WindowLabel:
        """Everything a SkillLabel says about one contact window: skill, probabilities,
        confidence (the skill's probability), novelty and the unfamiliar flag, with the
        window's Table I features; ValueError if the window is too short to measure."""
        z = extract(window)
        X = self._rows(z[None, :])  # checked once for both (the classifier's hot path)
        probs = self._proba(X)[0]
        best = int(np.argmax(probs))
        nov = float(self._novelty(X)[0])
        return WindowLabel(
            self.classes_[best], probs, float(probs[best]), nov, nov > UNFAMILIAR_ABOVE, z
        )

    def _proba(self, X: np.ndarray) -> np.ndarray:
        if self.pipeline_ is None:
            return np.ones((len(X), 1))
        if len(X) == 1 and self.fast_path_ is not None:
            return self.fast_path_.predict_proba(X[0])[None, :]
        with quiet_small_folds():
            return self.pipeline_.predict_proba(X)

    def _novelty(self, X: np.ndarray) -> np.ndarray:
        return self.novelty_(X * self.scaler_.scale_ + self.scaler_.min_)

    def _rows(self, X, what: str = 'cannot be labelled') -> np.ndarray:
        if not hasattr(self, 'training_features_'):  # check_is_fitted costs more per call
            from sklearn.exceptions import NotFittedError

            raise NotFittedError('this SkillModel is not fitted yet: call fit or load')
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != N_FEATURES:
            raise ValueError(f'feature rows must be (n, {N_FEATURES}), got {X.shape}')
        if not np.isfinite(X).all():
            raise ValueError(f'feature rows with NaN or infinite values {what}')
        return X

    def _extra_metadata(self) -> dict:
        """What the file records beyond the reserved fields: the given extra metadata and
        the C search of this fit (a loaded model carries its search in extra_metadata)."""
        extra = dict(self.extra_metadata or {})
        if self.c_search_ is not None:
            extra['c_search'] = self.c_search_
        return extra

    def _checked_fast_path(self) -> FastSvm | None:
        pipeline = self.pipeline_
        assert pipeline is not None  # called only for a fitted model of two or more skills
        try:
            with quiet_small_folds():
                fast = FastSvm(pipeline, self.training_features_)
            rows = self.training_features_[:: max(1, len(self.training_features_) // 16)][:16]
            with quiet_small_folds():
                ref = pipeline.predict_proba(rows)
            got = np.array([fast.predict_proba(r) for r in rows])
        except Exception:  # an SVC without the attributes we read
            return None
        # The same arithmetic in another order: equal to rounding, or not used at all.
        return fast if np.allclose(got, ref, rtol=0.0, atol=1e-9) else None

    # -- files --------------------------------------------------------------------------
    def metadata(self) -> dict:
        """The JSON record a model file keeps beside the training windows (its fields are
        checked on load by model_file.METADATA_FIELDS)."""
        from kroco_ros import __version__

        return {
            'format': FORMAT,
            'format_version': FORMAT_VERSION,
            'kroco_ros_version': __version__,
            'features_version': FEATURES_VERSION,
            'resample_hz': RESAMPLE_HZ,
            'feature_names': list(self.feature_names),
            'skills': list(self.classes_),
            'trained_on': str(self.trained_on),
            'n_training_windows': self.n_training_windows_,
            'model_version': int(self.model_version),
            'hyperparameters': {
                'scaler': 'MinMaxScaler(0, 1)',
                'kernel': 'rbf',
                'C': self.C_,
                'gamma': self.gamma,
                'probability': (
                    f'Platt sigmoids per pair of skills on {CALIBRATION_FOLDS}-fold '
                    'out-of-fold decision values (Lin, Lin and Weng 2007), pairwise coupling '
                    '(Wu, Lin and Weng 2004)'
                ),
                'random_state': RANDOM_STATE,
            },
            'novelty': self.novelty_.describe(),
            **(
                {'typical_duration_s': self.prefixes_.typical_duration_s}
                if self.prefixes_ is not None
                else {}
            ),
            'sklearn_version': _sklearn_version(),
            **{k: v for k, v in self._extra_metadata().items() if k not in RESERVED_FIELDS},
        }

    def save(self, path: str | os.PathLike) -> Path:
        """Write the model file (model_file.py) atomically: `path` holds the old file or
        the complete new one."""
        return model_file.write(
            path,
            self.metadata(),
            self.training_features_,
            self.training_skills_,
            self.training_groups_,
            None if self.prefixes_ is None else (self.prefixes_.features, self.prefixes_.skills),
        )

    @classmethod
    def load(cls, path: str | os.PathLike) -> SkillModel:
        """Read a model file and re-fit the model on its training windows; ModelError
        (one line) if the file is missing, corrupt or incompatible."""
        meta, Z, labels, extra = model_file.read(path)
        path = Path(path)
        hp = meta.get('hyperparameters', {})
        try:
            model = cls(
                C=float(hp.get('C', DEFAULT_C)),
                gamma=hp.get('gamma', 'scale'),
                trained_on=str(meta.get('trained_on', '')),
                model_version=int(meta.get('model_version', 1)),
                extra_metadata={k: v for k, v in meta.items() if k not in RESERVED_FIELDS},
            ).fit(Z, labels, extra.get('groups'))
            if 'prefixes' in extra:
                P, ps = extra['prefixes']
                durations = dict(meta.get('typical_duration_s', {}))
                model._with_prefixes(Prefixes(P, [skill_id(x) for x in ps], durations))
        except UnknownSkillError as e:
            raise ModelError(f'{path}: incompatible: {e}') from None
        except ValueError as e:
            raise ModelError(f'{path}: corrupt: {e}') from None
        if 'skills' in meta and list(meta['skills']) != list(model.classes_):
            raise ModelError(
                f'{path}: corrupt: metadata skills {meta["skills"]} do not match '
                f'the training windows {list(model.classes_)}'
            )
        return model


def _sklearn_version() -> str:
    import sklearn

    return sklearn.__version__
