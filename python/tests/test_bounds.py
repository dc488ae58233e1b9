"""abins.bounds against `abins bounds --format csv`, and the scalar error model."""

import csv
import io
import math

import numpy as np
import pytest

import abins

SECTIONS = {"table1": "table1", "curve": "curve", "requirement": "requirement", "installation": "installation"}


@pytest.mark.parametrize("rho", [0.1, 0.025])
def test_bounds_equal_the_cli(cli, rho):
    ours = abins.bounds(rho, angular_accel_rad_s2=50.0)
    for key, section in SECTIONS.items():
        out = cli("bounds", "--rho", rho, "--angular-acceleration", 50.0, "--format", "csv", "--section", section)
        rows = list(csv.reader(io.StringIO(out.stdout)))
        theirs = np.array([[float(x) for x in r] for r in rows[1:]])
        np.testing.assert_array_equal(ours[key], theirs)


def test_scalar_error_model():
    # SPEC §4: the paper's 3Δ/(2ρ|ω|), the tight bound half of it, and the
    # exact worst case equal to the tight one to first order at a small error.
    delta, rho, w = 1e-4, 0.1, 30.0
    paper = abins.rate_error_bound(delta, rho, w, kind="paper")
    tight = abins.rate_error_bound(delta, rho, w, kind="tight")
    exact = abins.rate_error_bound(delta, rho, w, kind="exact")
    assert paper == 3 * delta / (2 * rho * w) and tight == paper / 2
    assert exact > tight and math.isclose(exact, tight, rel_tol=1e-6)
    assert abins.required_accuracy(0.1, 30.0, 1.0) > 0
    with pytest.raises(abins.ConfigError, match="kind"):
        abins.rate_error_bound(1e-4, 0.1, 30.0, kind="nope")
    with pytest.raises(abins.ConfigError):
        abins.bounds(-1.0)
