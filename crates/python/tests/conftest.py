"""Where the tests find the shared data and the hdrkit command (for the byte-equality tests)."""

import os
import shutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """../shared/data beside the checkout, or a skip that says so."""
    d = Path(os.environ.get("HDRKIT_SHARED", REPO.parent / "shared")) / "data"
    if not d.is_dir():
        pytest.skip(f"SKIPPED: {d} is absent (the shared test data)")
    return d


@pytest.fixture(scope="session")
def cli() -> str:
    """The hdrkit command: $HDRKIT_BIN, else the workspace's release or debug build."""
    for c in [os.environ.get("HDRKIT_BIN"), REPO / "target/release/hdrkit", REPO / "target/debug/hdrkit"]:
        if c and Path(c).is_file():
            return str(c)
    found = shutil.which("hdrkit")
    if found:
        return found
    pytest.skip("SKIPPED: no hdrkit command (build it with cargo build -p hdrkit-cli)")
