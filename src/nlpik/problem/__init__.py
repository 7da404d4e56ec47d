"""The IK problem: goals, joint limits and linear constraints as a CasADi NLP."""

from __future__ import annotations

from nlpik.problem.builder import build_problem
from nlpik.problem.linear import LinearConstraints
from nlpik.problem.problem import FUNCTIONS, GoalBlock, Problem, ProblemCache

__all__ = [
    "FUNCTIONS",
    "GoalBlock",
    "LinearConstraints",
    "Problem",
    "ProblemCache",
    "build_problem",
]
