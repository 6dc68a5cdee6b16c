import os
import pathlib

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

REPO = pathlib.Path(__file__).resolve().parents[2]
SHARED = REPO.parent / "shared" / "data"


@pytest.fixture(scope="session")
def shared() -> pathlib.Path:
    assert SHARED.is_dir(), f"the shared data folder {SHARED} is missing"
    return SHARED


@pytest.fixture(scope="session")
def repo() -> pathlib.Path:
    return REPO
