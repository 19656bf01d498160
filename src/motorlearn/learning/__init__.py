"""Learners of inverse dynamics and the feedback-error-learning rule that trains them.

``FeedbackErrorLearning`` (eq. 2.5) and ``LWPRInverseModel`` (the paper's model) are loaded
on first use, so that importing the learner contract loads no more than it needs.
"""

from typing import Any

from motorlearn.learning.interface import InverseModel, InverseModelBase, Step

__all__ = ["FeedbackErrorLearning", "InverseModel", "InverseModelBase", "LWPRInverseModel", "Step"]


def __getattr__(name: str) -> Any:
    if name == "FeedbackErrorLearning":
        from motorlearn.learning.fel import FeedbackErrorLearning

        return FeedbackErrorLearning
    if name == "LWPRInverseModel":
        from motorlearn.learning.lwpr_model import LWPRInverseModel

        return LWPRInverseModel
    raise AttributeError(f"module 'motorlearn.learning' has no attribute {name!r}")
