"""The per-controller comparison table of a sweep (ftmanip.analysis.comparison): medians per system, the
samples that never converge counted, failed samples left out."""

from pathlib import Path

from ftmanip.analysis.comparison import table
from ftmanip.analysis.sweep import Spec


def test_medians_per_system_and_never_converged_counted():
    spec = Spec(Path("a.ssp"), (), systems=(Path("a.ssp"), Path("b.ssp")))
    rows = []
    for i, (ttol, t3) in enumerate([(1.0, 2.0), (3.0, None), (2.0, 4.0)]):
        rows.append({"system": "a", "id": i, "status": "ok", "Ttol": ttol, "T_1e-3": t3,
                     **{f"peak_u[{j}]": 10.0 * j + i for j in (1, 2, 3)},
                     **{f"rms_u[{j}]": 1.0 * j for j in (1, 2, 3)},
                     **{f"tv_u_per_s[{j}]": 100.0 * (i + 1) for j in (1, 2, 3)},
                     **{f"sat_window[{j}]": 0.5 if j == 1 else 0.0 for j in (1, 2, 3)}})
    rows.append({"system": "b", "id": 0, "status": "failed", "Ttol": 0.1})
    text = table(spec, rows)
    a = next(line for line in text.splitlines() if line.startswith("| a |"))
    assert a == ("| a | 2.00 | 3.00 (1 never) | 11.0 / 21.0 / 31.0 | 1.0 / 2.0 / 3.0 | 200 / 200 / 200 "
                 "| 0.50 / 0.00 / 0.00 |")
    b = next(line for line in text.splitlines() if line.startswith("| b |"))
    assert b == "| b | - | - | - / - / - | - / - / - | - / - / - | - / - / - |"
