"""Graded exercises: ``check("04.td_target", td_target)`` in a notebook, and the instructor's command line.

    python -m course_lib.grading build [--check]          # exercises/ from solutions/
    python -m course_lib.grading grade [--json OUT] [--timeout CPU_SECONDS] [--seed N] [limits] -- NB [NB ...]
"""

from course_lib.grading.session import check, score

__all__ = ["check", "score"]
