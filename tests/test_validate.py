"""The validation checks of granpois.validation as tests: quick ones in `make test`, all with -m validate.

Each check compares a measurement with kinetic theory or an exact identity and carries its own
tolerance and the reason for its size (see the module and docs/validation.md).
"""

import pytest

from granpois import validation

QUICK = [name for name, (_, quick) in validation.CHECKS.items() if quick]
LONG = [name for name, (_, quick) in validation.CHECKS.items() if not quick]


def _assert(result):
    assert result.passed, (f"{result.name}: measured {result.measured:.6g} +- {result.error:.2g}, expected "
                           f"{result.expected:.6g} within {result.tolerance:.3g} ({result.why})")


@pytest.mark.parametrize("name", QUICK)
def test_quick_check(name):
    _assert(validation.CHECKS[name][0]())


@pytest.mark.validate
@pytest.mark.parametrize("name", LONG)
def test_long_check(name):
    _assert(validation.CHECKS[name][0]())


def test_report_lists_every_check_with_its_tolerance_reason():
    result = validation.Check("x", "case", "run", 1.0, 0.1, 1.0, 0.5, "because").judge()
    text = validation.report([result])
    assert "| `x` | case | run | 1 ± 0.1 | 1 | 0.5 | pass |" in text
    assert "- `x`: because." in text
    failed = validation.Check("y", "c", "r", 2.0, 0.1, 1.0, 0.5, "w").judge()
    assert not failed.passed and "**FAIL**" in validation.report([failed])


def test_one_sided_checks_pass_at_or_above_the_bar():
    low = validation.Check("s", "c", "r", 4.9, 1.0, 5.0, 0.0, "w", one_sided=True).judge()
    high = validation.Check("s", "c", "r", 5.1, 1.0, 5.0, 0.0, "w", one_sided=True).judge()
    assert not low.passed and high.passed
    assert "| >= 5 | (one-sided) | pass |" in validation.report([high])
