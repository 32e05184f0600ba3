"""Throughput of full batched match rollouts: ``python benchmarks/bench_throughput.py [urwpg bench options]``.

The same as ``urwpg bench`` (see :mod:`urwpg_jax.commands.bench` for what is measured). Examples::

    python benchmarks/bench_throughput.py             # match3v3, striker vs striker, B = 64, 256, 1024
    python benchmarks/bench_throughput.py --batch 2048 --cycles 100 --json runs/bench.json
    python benchmarks/bench_throughput.py --devices 1           # one host device, for comparison

Run it on an otherwise idle machine: the numbers are wall-clock throughputs.
"""

from __future__ import annotations

import sys
from pathlib import Path

# Run from a checkout without installing: the repository root holds urwpg_jax and strategies.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from urwpg_jax.cli import main  # noqa: E402  (imports urwpg_jax, which sets the XLA flags before JAX starts)

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
