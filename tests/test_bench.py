"""``urwpg bench``: its options, records and table, and (slow) a real quick run on 2 host devices."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import urwpg_jax  # noqa: F401  (before jax)
from urwpg_jax import cli
from urwpg_jax.commands import bench

ROOT = Path(__file__).resolve().parents[1]
REQUIRED = ("batch", "match_steps_per_second", "fish_steps_per_second", "compile_seconds")


def _args(argv: list[str]):
    return cli.build_parser().parse_args(["bench", *argv])


def test_bench_argv__round_trips_through_the_parser():
    """The command line rebuilt for the re-executed child parses back to the same options."""
    argv = [
        "--mission",
        "match1v1",
        "--strategies",
        "demo_1v1",
        "striker",
        "--batch",
        "8",
        "16",
        "--cycles",
        "50",
        "--repeats",
        "2",
        "--devices",
        "2",
        "--physics",
        "clean",
        "--no-noise",
        "--reference-cycles",
        "0",
        "--seed",
        "3",
        "--quick",
        "--breakdown",
        "--json",
        "x.json",
    ]
    a = _args(argv)
    b = _args(bench._argv_of(a))
    assert vars(a) == vars(b)


def test_bench_machine__names_the_cpu():
    """machine() reports the CPU model of /proc/cpuinfo, the core count and the JAX version."""
    info = bench.machine()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        models = [
            ln.split(":", 1)[1].strip()
            for ln in cpuinfo.read_text().splitlines()
            if ln.lower().startswith("model name")
        ]
        if models:
            assert info["cpu"] == models[0]
    assert info["cores"] == os.cpu_count() and info["jax"]


def test_bench_table__one_row_per_record_with_ratios():
    """The Markdown table has a header, one row per record, and the machine line."""
    recs = [
        {
            "kind": "jax",
            "batch": 256,
            "cycles": 200,
            "devices": 2,
            "compile_seconds": 12.34,
            "match_steps_per_second": 25000.0,
            "fish_steps_per_second": 150000.0,
            "realtime_factor": 2500.0,
            "vs_reference": 1500.0,
            "cores_used": 1.93,
        },
        {
            "kind": "reference",
            "batch": 1,
            "cycles": 30,
            "devices": 1,
            "compile_seconds": 3.0,
            "match_steps_per_second": 16.7,
            "fish_steps_per_second": 100.0,
            "realtime_factor": 1.67,
            "vs_reference": 1.0,
            "cores_used": None,
        },
    ]
    info = {
        "mission": "match3v3",
        "strategies": ["striker", "striker"],
        "physics": "urwpg",
        "no_noise": False,
        "cpu": "Test CPU",
        "cores": 2,
        "jax": "0.0",
    }
    text = bench.table(recs, info)
    lines = text.splitlines()
    assert lines[0].startswith("match3v3 (striker vs striker") and "Test CPU, 2 cores" in lines[0]
    assert lines[4] == "| jax | 256 | 200 | 2 | 12.3 | 25 000 | 150 000 | 2 500.0 | 1 500.0 | 1.93 |"
    assert lines[5].startswith("| reference | 1 | 30 | 1 | 3.0 | 17 | 100 | 1.7 | 1.0 | - |")


def test_bench_measure_batch__batch_must_split_over_devices():
    """A batch that does not divide over the devices is refused with a size that does."""
    with pytest.raises(ValueError, match="multiple of --devices 2; use e.g. 6"):
        bench.measure_batch(None, (None, None), 5, 10, 2)


def test_bench_command__unknown_strategy_is_a_clear_error(capsys):
    """An unknown strategy name gives exit status 2 and lists the built-in names."""
    rc = cli.main(["bench", "--strategies", "nope", "striker", "--devices", "1", "--quick"])
    err = capsys.readouterr().err
    assert rc == 2 and "unknown strategy 'nope'" in err and "striker" in err


@pytest.mark.slow
def test_bench_command__quick_json_records(tmp_path):
    """`urwpg bench --quick --json F` on 2 host devices writes jax and reference records (required keys)."""
    out = tmp_path / "bench.json"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run(
        [sys.executable, "-m", "urwpg_jax.cli", "bench", "--quick", "--devices", "2", "--json", str(out)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=1200,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    records = json.loads(out.read_text())
    kinds = [r["kind"] for r in records]
    assert kinds == ["jax", "reference"], kinds
    for r in records:
        for k in REQUIRED:
            assert k in r and r[k] is not None, (k, r)
        assert r["fish_steps_per_second"] == pytest.approx(6 * r["match_steps_per_second"])
        assert r["match_steps_per_second"] > 0 and r["compile_seconds"] > 0
    jax_rec = records[0]
    assert jax_rec["devices"] == 2 and jax_rec["batch"] == 4 and jax_rec["cycles"] == 8
    assert jax_rec["vs_reference"] == pytest.approx(
        jax_rec["fish_steps_per_second"] / records[1]["fish_steps_per_second"]
    )
    assert "| jax | 4 | 8 | 2 |" in proc.stdout
