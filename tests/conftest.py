import pytest

# Import the installed pythonfmu before any FMU is loaded: a pythonfmu FMU puts its resources/ on
# sys.path and imports its bundled pythonfmu copy (without the builder's binaries) if none is loaded.
import pythonfmu.builder  # noqa: F401,E402


@pytest.fixture(scope="session")
def built():
    """Build (or confirm up to date) every FMU and SSP once per test session."""
    from ftmanip.build import build_all

    return [path for path, _ in build_all()]
