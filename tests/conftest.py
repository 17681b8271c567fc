import os
import shutil
import tempfile

import pytest

# Import the installed pythonfmu before any FMU is loaded: a pythonfmu FMU puts its resources/ on
# sys.path and imports its bundled pythonfmu copy (without the builder's binaries) if none is loaded.
import pythonfmu.builder  # noqa: F401,E402

# The whole suite, and every process it starts, gets a temp dir of its own; at the end anything
# in it but pytest's own folders fails the session (the suite must leave nothing behind), then the
# folder goes.
_SUITE_TMP = tempfile.mkdtemp(prefix="ftmanip-tests-")
os.environ["TMPDIR"] = _SUITE_TMP
tempfile.tempdir = None


def pytest_sessionfinish(session, exitstatus):
    left = sorted(n for n in os.listdir(_SUITE_TMP) if not n.startswith("pytest-of-"))
    if left:
        message = f"the test suite left {len(left)} entries in its temp dir: {', '.join(left)}"
        reporter = session.config.pluginmanager.get_plugin("terminalreporter")
        if reporter is not None:
            reporter.write_line(message, red=True)
        else:
            print(message)
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_unconfigure(config):
    shutil.rmtree(_SUITE_TMP, ignore_errors=True)


@pytest.fixture(scope="session")
def built():
    """Build (or confirm up to date) every FMU and SSP once per test session."""
    from ftmanip.build.project import build_all

    return [path for path, _ in build_all()]
