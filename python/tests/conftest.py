"""Shared fixtures: the repository's assets and a short quadrotor scenario."""

from pathlib import Path

import pytest

import flatbed

ROOT = Path(__file__).resolve().parents[2]
ASSETS = ROOT / "assets"
QUADROTOR = ASSETS / "scenarios" / "quadrotor.toml"

TINY_CAMPAIGN = """
name = "tiny"
seed = 7

[[plant]]
builtin = "three-tank"
mismatch = { az1 = [0.0, 0.1] }
noise_seeds = 2
faults = [{ target = "x1", kind = "additive", amplitude = 0.08, onset_s = 250.0 }]
"""


@pytest.fixture(scope="session")
def quad_design() -> flatbed.Design:
    """The default quadrotor scenario's design, made once for the session."""
    return flatbed.design(QUADROTOR)


@pytest.fixture(scope="session")
def quad_run(quad_design: flatbed.Design) -> flatbed.Run:
    """The default quadrotor scenario, run once for the session."""
    return flatbed.run(QUADROTOR, design=quad_design)


@pytest.fixture(scope="session")
def tiny_campaign(tmp_path_factory: pytest.TempPathFactory) -> flatbed.Campaign:
    """A four-run three-tank campaign, run once for the session."""
    d = tmp_path_factory.mktemp("campaign")
    f = d / "tiny.toml"
    f.write_text(TINY_CAMPAIGN)
    return flatbed.campaign(f, d / "out", jobs=2)
