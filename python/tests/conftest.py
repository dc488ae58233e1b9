"""Shared fixtures: the CLI binary the bindings are checked against, and
logs it simulates."""

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def cli():
    """Run `abins ...` (ABINS_BIN, else the workspace's release build); returns the completed process."""
    exe = Path(os.environ.get("ABINS_BIN", ROOT / "target" / "release" / "abins"))
    if not exe.exists():
        pytest.fail(f"{exe} missing: run `cargo build --release` first (or set ABINS_BIN)")

    def run(*args, check=True):
        p = subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True)
        if check and p.returncode != 0:
            raise AssertionError(f"abins {' '.join(map(str, args))} failed: {p.stderr}")
        return p

    return run


@pytest.fixture(scope="session")
def six_radial_log(cli, tmp_path_factory):
    """20 s of the spinning projectile on six radial accelerometers (MCAP, with truth and gyro)."""
    d = tmp_path_factory.mktemp("six")
    path = d / "log.mcap"
    cli("simulate", "--scenario", "spinning-projectile", "--geometry",
        ROOT / "fixtures" / "geometry" / "six_radial_rho0.1.toml", "-o", path, "--quiet")
    return path


@pytest.fixture(scope="session")
def triads_log(cli, tmp_path_factory):
    """The tumbling body on the MIMU4444's eight triads (MCAP), 60 s at 200 Hz."""
    d = tmp_path_factory.mktemp("triads")
    path = d / "log.mcap"
    cli("simulate", "--scenario", "tumbling", "--rate", "200", "--geometry",
        ROOT / "fixtures" / "geometry" / "mimu4444.toml", "-o", path, "--quiet")
    return path
