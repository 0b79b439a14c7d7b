"""Validation checks: the engine against exact identities and kinetic theory.

Each check runs a short simulation sized to reach its tolerance and returns a `Check` with the case,
the run length, the measured value and its statistical error, the expected value, the tolerance and
why it is that size. Theory, numbers and citations: docs/references.md (its sections are the
"anchors §n" the checks cite). `granpois validate` runs them and writes docs/validation.md; tests/test_validate.py runs them
too (the quick ones in `make test`, all of them with `-m validate`).

Modules: `core` (Check, the registry CHECKS, the engine driven directly), `theory` (the formulas not in
granpois.analysis.kinetic), one module per family of checks (`ledgers`, `equilibrium`, `cooling`,
`poiseuille`, `tc`, `roundoff`, `runs`; importing them registers their checks, in this order), and
`report` (run the checks, write the report).
"""

# importing a family registers its checks: this order is the order of `granpois validate` and of the report
from . import ledgers, equilibrium, cooling, poiseuille, tc, roundoff, runs  # noqa: F401, I001
from .core import CHECKS, Check, temperature
from .report import report, run

__all__ = ["CHECKS", "Check", "report", "run", "temperature"]
