"""The answer to one correction: what the classifier's core replies once a correction is
stored or refused, and again once a model contains it or its retraining failed
(kroco_msgs/SkillCorrectionReceipt), and what the teaching console shows. Its own module,
so the console has it without loading the model's scikit-learn."""

from __future__ import annotations

from dataclasses import dataclass, replace

#: The receipt's status, as kroco_msgs/SkillCorrectionReceipt's constants number them.
REFUSED, STORED, IN_MODEL, RETRAIN_FAILED = 0, 1, 2, 3
STATUS_NAMES = {
    REFUSED: 'refused',
    STORED: 'stored',
    IN_MODEL: 'in model',
    RETRAIN_FAILED: 'retraining failed',
}
#: The longest teacher name a correction may carry (as long as a skill name may be).
MAX_TEACHER = 64


@dataclass(frozen=True)
class Receipt:
    """The answer to one correction (kroco_msgs/SkillCorrectionReceipt)."""

    window_id: int
    stamp_ns: int  # the correction's stamp
    skill: str  # as the correction named it
    stored: bool  # durably stored before this receipt exists
    confirmed: bool  # the same skill as the label: a confirmed example
    reason: str  # why refused, why no model will contain it, why its retraining failed
    model_version: int  # the model version that contains it; 0: none does (yet)
    status: int = STORED  # REFUSED, STORED, IN_MODEL or RETRAIN_FAILED
    teacher: str = ''  # as the correction named them
    withdraw: bool = False  # the correction was a withdrawal

    @property
    def status_name(self) -> str:
        return STATUS_NAMES.get(self.status, f'status {self.status}')

    def later(self, status: int, model_version: int = 0, reason: str = '') -> Receipt:
        """The next receipt for the same correction."""
        return replace(self, status=status, model_version=model_version, reason=reason)
