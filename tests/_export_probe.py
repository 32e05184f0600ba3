"""Calling an exported strategy's private static C# methods by reflection on many inputs (Mono), to check
them bit for bit against the JAX functions they were written from where whole compat matches barely reach.

:func:`run` compiles the export of ``spec`` for a mission and a probe whose ``Main`` reads one line of int32
fields per input (float32 inputs as their bits; ``F(p[i])`` turns one back) and prints one line of int32
outputs (``B(x)``: a float's bits); ``body`` is the probe's per-line code, with ``t`` the Strategy type and
``hidden`` the binding flags of its private static methods.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

_PRELUDE = """using System;
using System.IO;
using System.Reflection;
class Probe
{
    static float F(string s) { return BitConverter.ToSingle(BitConverter.GetBytes(Convert.ToInt32(s)), 0); }
    static int B(object f) { return BitConverter.ToInt32(BitConverter.GetBytes((float)f), 0); }
    static void Main(string[] args)
    {
        Type t = Assembly.LoadFrom(args[0]).GetType("URWPGSim2D.Strategy.Strategy");
        BindingFlags hidden = BindingFlags.NonPublic | BindingFlags.Static;
"""


def bits(a: np.ndarray) -> np.ndarray:
    """float32 values as their int32 bit patterns (what the probe prints with ``B``)."""
    return np.asarray(a, np.float32).view(np.int32)


def run(tmp_path: Path, spec: str, mission: str, body: str, rows: np.ndarray) -> np.ndarray:
    """(N, K) int64: the probe's output lines for the (N, J) int32 input ``rows``; asserts every compile and
    the run succeed."""
    from urwpg_jax.csharp.export import ASSEMBLIES, write_strategy
    from urwpg_jax.csharp.toolchain import facade_dir

    fdir = facade_dir()
    refs = [f"-r:{fdir / (a + '.dll')}" for a in ASSEMBLIES]
    mcs = shutil.which("mcs") or "mcs"
    src = write_strategy(spec, mission, tmp_path / "Strategy.cs")
    dll, probe, probe_src = tmp_path / "Strategy.dll", tmp_path / "Probe.exe", tmp_path / "Probe.cs"
    probe_src.write_text(_PRELUDE + body + "    }\n}\n")
    for cmd in ([mcs, "-langversion:3", "-target:library", f"-out:{dll}", *refs, str(src)],
                [mcs, "-langversion:3", f"-out:{probe}", str(probe_src)]):
        out = subprocess.run(cmd, capture_output=True, text=True)
        assert out.returncode == 0, (out.stdout, out.stderr)
    (tmp_path / "in.txt").write_text("".join(" ".join(map(str, row)) + "\n" for row in rows))
    out = subprocess.run([shutil.which("mono") or "mono", str(probe), str(dll), str(tmp_path / "in.txt")],
                         capture_output=True, text=True, env={**os.environ, "MONO_PATH": str(fdir)})
    assert out.returncode == 0, out.stderr[-2000:]
    return np.array([[int(v) for v in line.split()] for line in out.stdout.splitlines() if line.strip()])
