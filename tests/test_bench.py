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
        "--one-program",
        "--fused",
        "--warm-start",
        "--json",
        "x.json",
        "--plot",
        "x.png",
    ]
    a = _args(argv)
    b = _args(bench._argv_of(a))
    assert vars(a) == vars(b)
    a = _args(["--mission", "all", "--batch", "64", "16384"])  # no --strategies: each mission's baseline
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
    per = jax_rec["compile_seconds_per_program"]  # what this B compiled, program by program
    assert {"init", "physics", "policy:striker", "finish"} <= set(per) and per["physics"] > 0
    assert jax_rec["compile_cpu_seconds_per_program"]["physics"] > 0  # process CPU seconds, steadier
    # bench compiles cold: every program traced, no persistent cache (--warm-start would use both)
    assert jax_rec["compile_sources"]["physics"] == [{"shard": 8, "source": "traced", "xla_cache": "off"}]
    assert jax_rec["shard_layout"] == [8]  # 4 matches on the ladder's 4 per device
    assert jax_rec["vs_reference"] == pytest.approx(
        jax_rec["fish_steps_per_second"] / records[1]["fish_steps_per_second"]
    )
    assert "| jax | 4 | 8 | 2 |" in proc.stdout


def test_bench_slot_strategies__each_mission_its_baseline_one_slot_per_team():
    """By default every team slot plays the mission's parametric baseline (one slot for a one-team mission);
    one given name fills every slot; a wrong count is refused naming the slots."""
    import strategies
    from urwpg_jax import make

    m3 = make("match3v3")
    assert bench.slot_strategies(m3, None) == ["striker", "striker"]
    race = make("obstacle_race")
    assert race.num_teams == 1
    assert bench.slot_strategies(race, None) == [strategies.parametric_for("obstacle_race")]
    rb = make("rainbow_ball_race")
    assert bench.slot_strategies(rb, ["demo_rainbow_ball_race"]) == ["demo_rainbow_ball_race"] * 2
    with pytest.raises(ValueError, match="1 team slot"):
        bench.slot_strategies(race, ["a", "b"])


def test_bench_mission_names__all_is_every_mission_and_unknown_is_refused():
    from urwpg_jax import missions

    assert bench.mission_names("all") == missions.names()
    assert bench.mission_names("Match3V3") == ["match3v3"]
    assert bench.mission_names("match3v3, snooker") == ["match3v3", "snooker"]
    with pytest.raises(ValueError, match="unknown mission"):
        bench.mission_names("nope")


def _rec(mission, batch, fsps, peak=None, cores=0.5):
    return {"kind": "jax", "mission": mission, "strategies": ["s"], "fish": 6, "batch": batch,
            "cores_used": cores, "compile_seconds": 1.0, "fish_steps_per_second": fsps,
            "peak_bytes_per_match": peak}


def test_bench_missions_table__best_batch_and_ratio_to_3v3():
    """Per mission the best B is reported, with its fish-steps/s over match3v3's best."""
    recs = [_rec("match3v3", 64, 100000.0), _rec("match3v3", 256, 200000.0),
            _rec("snooker", 64, 50000.0, cores=0.25), _rec("snooker", 256, 40000.0),
            {**_rec("snooker", 1, 10.0), "kind": "reference"}]
    lines = bench.missions_table(recs).splitlines()
    assert lines[2] == "| match3v3 | s | 6 | 256 | 1.0 | 200 000 | 1.00 | 400 000 | 1.00 |"
    assert lines[3] == "| snooker | s | 6 | 64 | 1.0 | 50 000 | 0.25 | 200 000 | 0.50 |"
    assert len(lines) == 4


def test_bench_plot__writes_the_scaling_figure(tmp_path):
    """--plot draws fish-steps/s and peak memory per match against B into the file."""
    recs = [_rec("match3v3", b, 1000.0 * b, 1e5 + b) for b in (64, 256, 1024)]
    path = bench.plot(recs, tmp_path / "scaling.png", "test")
    assert path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 5000
    text = bench.scaling_table(recs)
    assert "| match3v3 | 1024 | 1 024 000 | 2 048 000 | 0.50 | 101.0 |" in text


def test_bench_stage_table__differences_of_the_breakdown_variants():
    """stage_table: each stage's ns per fish-step is the difference of two variants' time per fish-step
    (e.g. the collision pass = full - no_collisions), with its share of the full step; the CPU columns scale
    each variant's time by its cores_used."""
    ns = {"": 3000.0, "no_collisions": 1000.0, "constant_policy": 2500.0, "neither": 200.0,
          "no_fish_fish": 1800.0, "no_second_detection": 2600.0, "no_fish_ball": 2700.0,
          "no_fish_border": 2800.0, "no_collisions_no_obs_noise": 950.0, "neither_no_pose_noise": 170.0}
    recs = [{"kind": "jax" + (":" + k if k else ""), "batch": 64, "fish_steps_per_second": 1e9 / v,
             "cores_used": 2.0 if k == "no_collisions" else 1.0} for k, v in ns.items()]
    recs.append({"kind": "jax", "batch": 16, "fish_steps_per_second": 1.0})  # another B: ignored
    rows = {ln.split("|")[1].strip(): [c.strip() for c in ln.split("|")[2:6]]
            for ln in bench.stage_table(recs, 64).splitlines()[2:]}

    def cell(name: str) -> tuple[float, str]:
        return float(rows[name][0]), rows[name][1]

    assert cell("collision pass") == (2000.0, "66.7%")
    assert float(rows["collision pass"][2]) == 3000.0 - 2000.0  # CPU: no_collisions ran on 2 cores
    assert cell("fish-fish, first detection")[0] == 1200.0 - 400.0
    assert cell("fish-fish, rollback + second detection + response")[0] == 400.0
    assert cell("fish-ball")[0] == 300.0 and cell("fish-border")[0] == 200.0
    assert cell("rest of the pass (gates, compaction, ball-border)")[0] == 2000.0 - 1200.0 - 300.0 - 200.0
    assert cell("policy + observation")[0] == 800.0 and cell("of which observation noise")[0] == 50.0
    assert cell("kinematics, pose noise, rules, tails, loop")[0] == 200.0
    assert cell("of which pose noise")[0] == 30.0 and cell("full step") == (3000.0, "100.0%")
    assert bench.stage_table(recs[:3], 64) == ""  # without every variant: no table
