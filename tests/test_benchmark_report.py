"""The benchmarks' shared report (benchmarks/_report.py): what it records about the box."""

import json
import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import _report  # noqa: E402


def test_box_description_names_the_cpu_and_times_a_probe():
    """The probe is a real LAPACK solve: its time is a positive, finite number (how long it
    takes is the benchmarks' business, not asserted here), the CPU named, the load a number
    (a small probe keeps the test cheap)."""
    box = _report.box_description(probe_size=64)
    assert isinstance(box["cpu_model"], str) and box["cpu_model"]
    assert box["cpu_count"] >= 1
    assert box["load_average_1min"] >= 0.0
    probe = box["probe_lapack_64_seconds"]
    assert isinstance(probe, float) and math.isfinite(probe) and probe > 0.0


def test_report_writes_the_box_into_the_json(tmp_path, monkeypatch, capsys):
    """report() adds the emitters and the box to the caller's keys, prints every key and
    writes them all to the JSON."""
    monkeypatch.setattr(_report, "PROBE_SIZE", 64)   # a cheap probe
    path = tmp_path / "out.json"
    _report.report({"value": 1.5, "panels": 10}, str(path))
    data = json.loads(path.read_text())
    printed = capsys.readouterr().out
    assert data["value"] == 1.5 and data["panels"] == 10
    for key in ("value", "panels", "xla_emitters", "cpu_model", "cpu_count",
                "load_average_1min", "probe_lapack_64_seconds"):
        assert key in data, key
        assert key in printed, key


@pytest.mark.parametrize("text, expected", [
    ("processor\t: 0\nmodel name\t: AMD EPYC\ncpu family\t: 25\nmodel\t\t: 17\n\n"
     "processor\t: 1\nmodel name\t: other\n", "AMD EPYC (cpu family 25, model 17)"),
    ("processor\t: 0\nmodel name\t: Some CPU\n", "Some CPU"),
])
def test_cpu_model_reads_the_first_processor(tmp_path, monkeypatch, text, expected):
    """Only the first processor's block is read, and its family and model are appended."""
    info = tmp_path / "cpuinfo"
    info.write_text(text)
    real_open = open

    def fake_open(name, *args, **kwargs):
        return real_open(info if name == "/proc/cpuinfo" else name, *args, **kwargs)

    monkeypatch.setattr("builtins.open", fake_open)
    assert _report.cpu_model() == expected
