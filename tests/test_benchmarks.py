"""The benchmark battery reads what benchmarks/reconstruct.py prints (benchmarks/battery.py)."""

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def _battery():
    spec = importlib.util.spec_from_file_location("battery", BENCH / "battery.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_battery_parses_the_mean_line_of_the_reconstruct_benchmark():
    battery = _battery()
    line = ("mean over cases:\n  sequence MPJPE 136.2  rootrel 52.0  PA 42.6  worst rootrel 108.7  keywrong 0.015  "
            "side 0.139  side10 0.059  fps(min) 200  hidden 184.6\n")
    m = battery.parse_means("clip ...\n" + line)
    assert m == {"MPJPE": 136.2, "rootrel": 52.0, "PA": 42.6, "worst rootrel": 108.7, "keywrong": 0.015,
                 "side": 0.139, "side10": 0.059, "fps(min)": 200.0, "hidden": 184.6}
    assert battery.parse_means("no summary here") == {}
    assert set(battery.CONDITIONS) >= {"level", "exact", "missing", "nocam", "down20", "asfamc"}


def test_battery_reads_a_real_run_of_the_reconstruct_benchmark():
    out = subprocess.run([sys.executable, str(BENCH / "reconstruct.py"), "--methods", "sequence", "--yaw", "0",
                          "--noise", "2", "--height-only", "--max-frames", "60"],
                         capture_output=True, text=True, check=True).stdout
    m = _battery().parse_means(out)
    cases = [line.split() for line in out.splitlines() if line.startswith("cmu_")]
    assert len(cases) == 4
    assert m["rootrel"] == pytest.approx(sum(float(c[5]) for c in cases) / 4, abs=0.06)
    assert m["MPJPE"] == pytest.approx(sum(float(c[4]) for c in cases) / 4, abs=0.06)


def test_battery_refuses_an_unknown_condition(capsys):
    assert _battery().main(["--conditions", "level,nonsense"]) == 1
    assert "unknown condition(s) nonsense" in capsys.readouterr().err
