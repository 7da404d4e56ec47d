"""The error the motion tools raise on bad input (paths, velocity curves, keyframes, clips)."""

from __future__ import annotations

from nlpik.errors import NlpikError


class MotionError(NlpikError, ValueError):
    """Bad motion input; the message names the item or key, what is wrong and what is valid."""
