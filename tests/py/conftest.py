"""Shared test configuration: where the test meshes live (inside the repository, so that a
clone anywhere passes)."""
from pathlib import Path

import pytest

#: Test data shipped with the repository (tests/data).
DATA = Path(__file__).resolve().parents[1] / "data"
#: The YCB scans (tests/data/ycb, CC BY 4.0: see its README.md).
YCB = DATA / "ycb"


@pytest.fixture(scope="session")
def ycb_dir() -> Path:
    """Folder of the YCB test scans (STL files, and 044_flat_screwdriver.obj)."""
    return YCB
