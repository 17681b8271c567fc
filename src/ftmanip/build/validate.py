"""validate_fmu(path) -> list of findings (empty when clean).

Runs, in-process:
* fmpy's validation (``fmpy.validation.validate_fmu``: XML schema, variable names, ModelStructure,
  units, start values -- what ``fmpy validate X.fmu`` prints);
* fmu-manipulation-toolbox's checkers (what ``fmutool -input X.fmu -check`` runs:
  FMI XSD conformity + semantic checks); every ERROR record they log is a finding.
"""
from __future__ import annotations

import logging
from pathlib import Path
from typing import List


def fmpy_findings(path: Path) -> List[str]:
    from fmpy.validation import validate_fmu as _fmpy_validate
    return [f"fmpy: {p}" for p in _fmpy_validate(str(path))]


class _Collect(logging.Handler):
    def __init__(self):
        super().__init__(logging.ERROR)
        self.records: List[str] = []

    def emit(self, record):
        self.records.append(record.getMessage())


def fmutool_findings(path: Path) -> List[str]:
    from fmu_manipulation_toolbox.checker import get_checkers
    from fmu_manipulation_toolbox.operations import FMU

    log = logging.getLogger("fmu_manipulation_toolbox")
    h = _Collect()
    log.addHandler(h)
    try:
        with FMU(str(path)) as fmu:
            for checker in get_checkers():
                fmu.apply_operation(checker(), None)
    except Exception as e:  # noqa: BLE001 - unreadable FMU etc.
        h.records.append(f"{type(e).__name__}: {e}")
    finally:
        log.removeHandler(h)
    return [f"fmutool: {m}" for m in h.records]


def validate_fmu(path) -> List[str]:
    path = Path(path)
    return fmpy_findings(path) + fmutool_findings(path)


if __name__ == "__main__":
    import sys
    bad = 0
    for p in sys.argv[1:]:
        f = validate_fmu(p)
        bad |= bool(f)
        print(p, "OK" if not f else "\n  " + "\n  ".join(f))
    sys.exit(1 if bad else 0)
