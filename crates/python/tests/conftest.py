"""Shared helpers of the terrawatt Python tests: the repository, the CLI binary to compare
against (TERRAWATT_BIN, set by `cargo xtask test`) and a way to run it."""

import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]


def terrawatt_bin() -> str:
    b = os.environ.get("TERRAWATT_BIN")
    if b:
        return b
    for profile in ("release", "debug"):
        p = ROOT / "target" / profile / "terrawatt"
        if p.exists():
            return str(p)
    pytest.skip("no terrawatt binary (set TERRAWATT_BIN or build terrawatt-cli)")


def run_cli(*args: str, cwd=None) -> subprocess.CompletedProcess:
    out = subprocess.run([terrawatt_bin(), *map(str, args)], capture_output=True, text=True, cwd=cwd)
    assert out.returncode == 0, out.stderr
    return out


def cli_json(*args: str):
    return json.loads(run_cli(*args).stdout)


@pytest.fixture
def root() -> pathlib.Path:
    return ROOT
