"""The answer to one correction: what the classifier's core replies once a correction is
stored or refused (kroco_msgs/SkillCorrectionReceipt), and what the teaching console shows.
Its own module, so the console has it without loading the model's scikit-learn."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Receipt:
    """The answer to one correction (kroco_msgs/SkillCorrectionReceipt)."""

    window_id: int
    stamp_ns: int  # the correction's stamp
    skill: str  # as the correction named it
    stored: bool  # durably stored before this receipt exists
    confirmed: bool  # the same skill as the label: a confirmed example
    reason: str  # why refused; '' when stored
    model_version: int  # first model version that includes it (0 when refused or no retraining)
