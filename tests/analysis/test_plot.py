"""Tests of ftmanip.analysis.plot: the five PNG figures from a synthetic result (array and CSV)."""
import numpy as np
import pytest

pytest.importorskip("matplotlib")

from ftmanip.analysis.plot import plot_results  # noqa: E402
from ftmanip.systems.inprocess import columns  # noqa: E402
from ftmanip.core.results import write_csv  # noqa: E402
from ftmanip.systems.scenarios import CORRECTED  # noqa: E402

COLUMNS = columns(CORRECTED)

NAMES = ("fig3_velocity", "fig4_disturbance", "fig5_tracking", "tracking_error", "commands")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def result():
    t = np.linspace(0.0, 1.0, 101)
    out = np.empty(len(t), dtype=[("time", np.float64)] + [(c, np.float64) for c in COLUMNS])
    out["time"] = t
    for k, c in enumerate(COLUMNS):
        out[c] = (np.sin if k % 2 else np.cos)(2 * np.pi * t * (1 + k % 3)) * (1 + k / 10)
    out["plant.x[1]"] = out["trajectory.xd[1]"]   # exact zeros in the error: log floor path
    return out


def _check(paths, tmp_dir, prefix=""):
    assert [p.name for p in paths] == [f"{prefix}{n}.png" for n in NAMES]
    for p in paths:
        assert p.parent == tmp_dir and p.is_file()
        assert p.stat().st_size > 10_000, p
        assert p.read_bytes()[:8] == PNG_MAGIC, p


def test_plot_array(result, tmp_path):
    limits = {"u_upper": [5.0, 3.0, 2.0], "u_lower": [5.0, 3.0, 2.0]}
    _check(plot_results(result, tmp_path, limits=limits), tmp_path)


def test_plot_csv(result, tmp_path):
    csv = tmp_path / "run.csv"
    write_csv(csv, result)
    out = tmp_path / "figs"
    _check(plot_results(csv, out, prefix="run_"), out, prefix="run_")
    _check(plot_results(str(csv), out), out)
