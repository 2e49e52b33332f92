"""The examples in python/examples run from the repository root and print what they say."""

import subprocess
import sys

import pytest

from conftest import ROOT

EXAMPLES = ROOT / "python" / "examples"


def run_example(name: str, tmp_path, *args: str) -> str:
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        env={"MPLCONFIGDIR": str(tmp_path), "PATH": "/usr/bin:/bin"},
    )
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_design_reuse_isolates_every_size(tmp_path):
    lines = [l for l in run_example("design_reuse.py", tmp_path).splitlines() if "bias" in l]
    assert len(lines) == 4
    for line in lines:
        # "θ bias 0.03 rad: isolated Fx5, estimate 0.0308"
        amp = float(line.split()[2])
        est = float(line.rsplit(" ", 1)[1])
        assert "isolated Fx5" in line
        assert abs(est - amp) < 0.1 * amp + 0.002, line


def test_campaign_into_pandas(tmp_path):
    pytest.importorskip("pandas")
    text = run_example("campaign_pandas.py", tmp_path)
    assert "false_alarm" in text and "correct" in text


def test_residual_plot(tmp_path):
    pytest.importorskip("matplotlib")
    png = tmp_path / "residuals.png"
    assert f"wrote {png}" in run_example("residual_plot.py", tmp_path, str(png))
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_faulty_quadrotor_env(tmp_path):
    pytest.importorskip("gymnasium")
    text = run_example("faulty_quadrotor_env.py", tmp_path)
    episodes = [l for l in text.splitlines() if l.startswith("episode")]
    assert len(episodes) == 3 and "steps/s" in text


def test_plan_with_python_control(tmp_path):
    pytest.importorskip("control")
    lines = run_example("plan_with_python_control.py", tmp_path).splitlines()
    assert len([l for l in lines if l.startswith("t =")]) == 11
    err = float(lines[-1].rsplit(" ", 2)[1])
    assert err < 1e-9, lines[-1]
