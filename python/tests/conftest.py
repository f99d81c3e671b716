"""Shared helpers of genu's Python tests: where the data and the `genu` binary are.

The data directory is ``GENU_DATA`` (default: ``../shared/data`` from the repository, as for
the Rust tests); the binary the bindings are compared with is ``GENU_BIN`` (default:
``target/release/genu`` in the repository). Missing data or binary skips the test loudly;
with ``GENU_REQUIRE_DATA=1`` (CI) it fails instead.
"""

from __future__ import annotations

import os
import subprocess
import warnings
from pathlib import Path
from typing import List

import pytest

REPO = Path(__file__).resolve().parents[2]
DATA = Path(os.environ.get("GENU_DATA") or REPO.parent / "shared" / "data")
GENU_BIN = Path(os.environ.get("GENU_BIN") or REPO / "target" / "release" / "genu")


def require(path: Path, what: str) -> Path:
    """``path`` if it exists; else a loud skip (a failure under ``GENU_REQUIRE_DATA=1``)."""
    if path.exists():
        return path
    message = f"{what} missing: {path} (set GENU_DATA / GENU_BIN)"
    if os.environ.get("GENU_REQUIRE_DATA") == "1":
        pytest.fail(f"GENU_REQUIRE_DATA=1 but {message}")
    warnings.warn(f"SKIPPED: {message}")
    pytest.skip(message)


def data(relative: str) -> Path:
    """A file of the data directory (see :func:`require`)."""
    return require(DATA / relative, "data file")


def run_genu(args: List[str], check: bool = True) -> subprocess.CompletedProcess:
    """Runs the ``genu`` binary with ``args`` (text output)."""
    binary = require(GENU_BIN, "the genu binary (cargo build --release -p genu-host --bin genu)")
    result = subprocess.run(
        [str(binary), *args], capture_output=True, text=True, env={**os.environ, "NO_COLOR": "1"}
    )
    if check and result.returncode != 0:
        raise AssertionError(f"genu {' '.join(args)} exited {result.returncode}: {result.stderr}")
    return result


def cli_cell(x: float) -> str:
    """A number as the CLI's CSVs write it (Rust's ``{:.6}``; ``NaN`` for NaN)."""
    if x != x:
        return "NaN"
    if x in (float("inf"), float("-inf")):
        return "inf" if x > 0 else "-inf"
    return f"{x:.6f}"
