import pytest


@pytest.fixture(scope="session")
def built():
    """Build (or confirm up to date) every FMU and SSP once per test session."""
    from ftmanip.build import build_all

    return [path for path, _ in build_all()]
