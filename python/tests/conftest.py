"""What the tests of the `xface` package share: the repository, the `xface` binary they check
against, and the real data in ../shared.

A test whose input is missing skips with a visible `SKIPPED:` line, or fails where CI sets
XFACE_NO_SKIPS (as the Rust tests do)."""

import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SHARED = REPO.parent / "shared"


def need(path: Path, what: str) -> Path:
    """`path`, or a skip (a failure under XFACE_NO_SKIPS) saying what is missing."""
    if path.exists():
        return path
    reason = f"{what}: {path} is missing"
    if os.environ.get("XFACE_NO_SKIPS"):
        pytest.fail(f"XFACE_NO_SKIPS is set and {reason}")
    print(f"SKIPPED: {reason}")
    pytest.skip(reason)


@pytest.fixture(scope="session")
def joy() -> Path:
    """Xface's own joy.fap (../shared)."""
    return need(SHARED / "data" / "xface" / "faps" / "joy.fap", "Xface's joy.fap")


@pytest.fixture(scope="session")
def xface_cli():
    """Runs the `xface` binary the workspace built (XFACE_BIN, else target/debug/xface)."""
    binary = Path(os.environ.get("XFACE_BIN", REPO / "target" / "debug" / "xface"))
    need(binary, "the xface binary (cargo build)")

    def run(*args: str) -> str:
        done = subprocess.run([str(binary), *args], capture_output=True, text=True)
        assert done.returncode == 0, f"xface {' '.join(args)} failed:\n{done.stderr}"
        return done.stdout

    return run
