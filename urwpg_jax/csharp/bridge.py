"""A team's C# strategy as a Python ``IStrategy``: one Mono process per team, one message per cycle.

:class:`CSharpStrategy` compiles the strategy (a ``.cs`` file or a folder of them) against the facade, starts
``mono urwpg-strategy-host.exe``, instantiates ``URWPGSim2D.Strategy.Strategy`` there (one instance per
team, for the whole match; its static fields belong to this team's process, as to its AppDomain in the
original) and forwards every ``GetDecision(mission, teamId)`` call: the Mission view it is handed is sent
field for field (:mod:`.protocol`), the host builds a fresh C# Mission from it and returns the decisions.

Faults, each reported naming the strategy file, the team and (by the Match) the cycle:
  * compile error: :class:`~urwpg_jax.reference.loader.StrategyLoadError` at load time, with mcs's messages
    (file and line); so is a missing class ``URWPGSim2D.Strategy.Strategy`` or a constructor that throws.
  * an exception in GetDecision: :class:`CSharpStrategyException` (with the C# stack trace). The reference
    Match treats it as the original does: the team's fish keep their previous decisions, and the fault is
    recorded.
  * no answer within ``cycle_timeout`` seconds, a crash of the process, a wrong number of decisions:
    :class:`~urwpg_jax.reference.faults.StrategyAbort`; the process is killed and the Match raises
    ``StrategyError`` with the record of the cycles played.
No process outlives its strategy: :meth:`CSharpStrategy.close` (also on ``with``, on garbage collection and at
interpreter exit) ends it.
"""

from __future__ import annotations

import atexit
import collections
import contextlib
import os
import select
import subprocess
import sys
import threading
import time
import weakref
from pathlib import Path
from typing import Any

import numpy as np

from ..reference.faults import StrategyAbort
from ..reference.loader import StrategyLoadError
from . import DEFAULT_CYCLE_TIMEOUT
from . import protocol as P  # noqa: N812  (P.DECIDE reads as the protocol's names)
from .toolchain import HOST_EXE, CompiledStrategy, compile_strategy, facade_dir, toolchain

LOAD_TIMEOUT = 60.0  # [s] for the host to start and construct the strategy
OUTPUT_ENV = "URWPG_CSHARP_OUTPUT"  # "1": echo the strategies' console output to stderr as it comes
_TAIL_LINES = 40

_LIVE: weakref.WeakSet[CSharpStrategy] = weakref.WeakSet()


class CSharpStrategyException(RuntimeError):  # noqa: N818  (it reports the C# exception, type and trace)
    """GetDecision threw in C#. ``exc_type``, ``message``: the C# exception; ``trace``: its full text with the
    stack trace (file and line where the strategy was compiled with debug information)."""

    def __init__(self, label: str, exc_type: str, message: str, trace: str) -> None:
        super().__init__(f"C# strategy {label}: {trace.strip() or exc_type + ': ' + message}")
        self.exc_type, self.message, self.trace = exc_type, message, trace


def _check_timeout(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (0 < float(value) < 1e6):
        raise ValueError(f"{what}={value!r} must be a number of seconds > 0 (e.g. 10)")
    return float(value)


class CSharpStrategy:
    """A C# strategy in its own Mono process, usable wherever an ``IStrategy`` is (``reference.Match``).

    Args:
      source: a ``.cs`` file or a folder of ``.cs`` files (a team's strategy project, its own
        ``StrategyHelper.cs`` included), or an already compiled :class:`~.toolchain.CompiledStrategy`.
      cycle_timeout: seconds one ``GetDecision`` may take before the process is killed (default 10).
      load_timeout: seconds for the process to start and construct the strategy.
    Raises:
      MonoNotFoundError: Mono is not installed. FileNotFoundError, StrategyLoadError: see the module doc.
    """

    def __init__(
        self,
        source: str | os.PathLike[str] | CompiledStrategy,
        *,
        cycle_timeout: float | None = None,
        load_timeout: float = LOAD_TIMEOUT,
    ) -> None:
        self.cycle_timeout = (
            DEFAULT_CYCLE_TIMEOUT if cycle_timeout is None else _check_timeout(cycle_timeout, "cycle_timeout")
        )
        load_timeout = _check_timeout(load_timeout, "load_timeout")
        self.compiled = source if isinstance(source, CompiledStrategy) else compile_strategy(source)
        self.label = self.compiled.label
        self.source = self.compiled.sources[0] if len(self.compiled.sources) == 1 else Path(self.label)
        self._tail: collections.deque[str] = collections.deque(maxlen=_TAIL_LINES)
        self._echo = os.environ.get(OUTPUT_ENV, "") not in ("", "0")
        self._dead: str | None = None  # why the process is gone (then every call raises)
        self._calls = 0
        self.last_micros = 0  # microseconds the last GetDecision spent inside the C# strategy
        self._buf = bytearray()
        tc = toolchain()
        host = facade_dir() / HOST_EXE
        self._proc: subprocess.Popen[bytes] | None = subprocess.Popen(
            [tc.mono, "--debug", str(host)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            close_fds=True,
            start_new_session=True,
        )
        _LIVE.add(self)
        self._finalizer = weakref.finalize(self, _kill, self._proc)
        # The thread holds no reference to self, so an unclosed strategy can still be garbage collected.
        self._stderr_thread = threading.Thread(
            target=_drain,
            args=(self._proc.stderr, self._tail, self._echo, self.label),
            daemon=True,
            name="csharp-stderr",
        )
        self._stderr_thread.start()
        try:
            kind, body = self._request(P.hello(str(self.compiled.dll)), load_timeout, "loading")
        except StrategyAbort as exc:
            self.close()
            raise StrategyLoadError(str(exc)) from None
        if kind == P.ERROR:
            msg = P.Reader(body).str()
            self.close()
            raise StrategyLoadError(f"C# strategy {self.label}: {msg}")
        if kind != P.READY:
            self.close()
            raise StrategyLoadError(
                f"C# strategy {self.label}: the host answered message type {kind:#x} to HELLO"
            )
        r = P.Reader(body)
        version, ok, text = r.i32(), r.u8(), r.str()
        if version != P.VERSION:
            self.close()
            raise StrategyLoadError(
                f"C# strategy {self.label}: host protocol {version}, expected {P.VERSION}"
            )
        self._name, self._name_error = (text, None) if ok else (None, text)

    # ------------------------------------------------------------------------------------------- IStrategy
    def GetTeamName(self) -> str:  # noqa: N802  (IStrategy member name)
        """The name the C# ``GetTeamName()`` returned at load time (raises if it threw)."""
        if self._name_error is not None:
            raise CSharpStrategyException(self.label, "", "", f"GetTeamName threw: {self._name_error}")
        return self._name or ""

    def GetDecision(self, mission: Any, teamId: int) -> list[Any] | None:  # noqa: N802, N803
        """Send the Mission view, run the C# ``GetDecision(mission, teamId)``, return its decisions.

        Returns:
          a list of :class:`~urwpg_jax.reference.model.Decision` (as many as the C# array holds), or None when
          the C# method returned null.
        Raises:
          CSharpStrategyException: the C# method threw. StrategyAbort: no answer in time (the process is
            killed), the process died, or the array's length is not the team's fish count.
        """
        from ..reference.model import Decision

        self._calls += 1
        cycle = self._cycle_of(mission)
        kind, body = self._request(
            P.decide(cycle, teamId, mission),
            self.cycle_timeout,
            f"GetDecision (call {self._calls}, teamId {teamId})",
        )
        r = P.Reader(body)
        if kind == P.EXCEPTION:
            exc_type, message, trace = r.str() or "", r.str() or "", r.str() or ""
            raise CSharpStrategyException(self.label, exc_type, message, trace)
        if kind != P.DECISIONS:
            self._fail(f"the host answered message type {kind:#x} to DECIDE: {self._text(kind, body)}")
        codes, self.last_micros, _ = r.codes()
        if codes is None:
            return None
        n = self._fish_count(mission, teamId)
        if n is not None and codes.shape[0] != n:
            raise StrategyAbort(
                f"C# strategy {self.label}: GetDecision returned {codes.shape[0]} decisions for "
                f"the {n} fish of TeamsRef[{teamId}] (FishCntPerTeam); return one Decision per fish"
            )
        return [Decision(int(v), int(t)) for v, t in codes]

    # ------------------------------------------------------------------------------------------- tests
    def echo(self, mission: Any) -> dict[str, str]:
        """What the host decodes from ``mission``: ``{member path: value}`` (:func:`.protocol.parse_dump`)."""
        kind, body = self._request(P.echo(mission), self.cycle_timeout, "ECHO")
        if kind != P.DUMP:
            self._fail(f"the host answered message type {kind:#x} to ECHO")
        return P.parse_dump(P.Reader(body).str() or "")

    # ------------------------------------------------------------------------------------------- lifetime
    @property
    def alive(self) -> bool:
        return self._proc is not None and self._proc.poll() is None and self._dead is None

    @property
    def pid(self) -> int | None:
        return None if self._proc is None else self._proc.pid

    def output(self) -> str:
        """The last lines the strategy wrote to its console (stdout and stderr)."""
        return "\n".join(self._tail)

    def close(self) -> None:
        """End the process (BYE, then kill after 2 s). Idempotent."""
        proc, self._proc = self._proc, None
        if proc is None:
            return
        _LIVE.discard(self)
        try:
            if proc.poll() is None and self._dead is None and proc.stdin is not None:
                proc.stdin.write(P.frame(P.BYE))
                proc.stdin.flush()
        except OSError:
            pass
        try:
            proc.wait(timeout=2.0)
        except subprocess.TimeoutExpired:
            _kill(proc)
        for s in (proc.stdin, proc.stdout):
            try:
                if s is not None:
                    s.close()
            except OSError:
                pass
        self._finalizer.detach()
        if self._dead is None:
            self._dead = "it was closed"

    def __enter__(self) -> CSharpStrategy:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "running" if self.alive else f"closed ({self._dead})"
        return f"CSharpStrategy({self.label!r}, pid {self.pid}, {state})"

    # ------------------------------------------------------------------------------------------- plumbing
    @staticmethod
    def _cycle_of(mission: Any) -> int:
        try:
            cp = mission.CommonPara
            total = int(cp.TotalSeconds) * 1000 // max(1, int(cp.MsPerCycle))
            return total - int(cp.RemainingCycles)
        except (AttributeError, TypeError, ValueError):
            return -1

    @staticmethod
    def _fish_count(mission: Any, team_id: int) -> int | None:
        try:
            return len(mission.TeamsRef[team_id].Fishes)
        except (AttributeError, IndexError, TypeError):
            return None

    def _text(self, kind: int, body: bytes) -> str:
        try:
            return P.Reader(body).str() or ""
        except P.ProtocolError:
            return repr(body[:80])

    def _fail(self, why: str) -> None:
        """Kill the process, remember why, and raise StrategyAbort naming the strategy."""
        self._dead = why
        proc = self._proc
        if proc is not None:
            _kill(proc)
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(timeout=5.0)
            self._stderr_thread.join(timeout=1.0)
        tail = self.output()
        raise StrategyAbort(
            f"C# strategy {self.label}: {why}" + (f"\nits last output:\n{tail}" if tail else "")
        )

    def _request(self, message: bytes, timeout: float, what: str) -> tuple[int, bytes]:
        proc = self._proc
        if proc is None or self._dead is not None:
            raise StrategyAbort(f"C# strategy {self.label} is not running ({self._dead or 'closed'})")
        try:
            assert proc.stdin is not None
            proc.stdin.write(message)
            proc.stdin.flush()
        except (BrokenPipeError, OSError):
            self._died(proc, what)
        deadline = time.monotonic() + timeout
        head = self._read(proc, 4, deadline, what, timeout)
        length = int.from_bytes(head, "little")
        if length < 1 or length > (1 << 28):
            self._fail(f"protocol error during {what}: frame length {length}")
        body = self._read(proc, length, deadline, what, timeout)
        return body[0], bytes(body[1:])

    def _read(
        self, proc: subprocess.Popen[bytes], n: int, deadline: float, what: str, timeout: float
    ) -> bytes:
        assert proc.stdout is not None
        fd = proc.stdout.fileno()
        buf = self._buf
        while len(buf) < n:
            left = deadline - time.monotonic()
            if left <= 0:
                self._fail(
                    f"{what} did not answer within {timeout:g} s (cycle timeout; --cycle-timeout / "
                    "cycle_timeout= to change it): the process was killed"
                )
            ready, _, _ = select.select([fd], [], [], left)
            if not ready:
                continue
            chunk = os.read(fd, max(65536, n - len(buf)))
            if not chunk:
                self._died(proc, what)
            buf += chunk
        out = bytes(buf[:n])
        del buf[:n]
        return out

    def _died(self, proc: subprocess.Popen[bytes], what: str) -> None:
        try:
            code = proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            code = None
        self._stderr_thread.join(timeout=1.0)
        self._fail(
            f"its process exited (code {code}) during {what}"
            if code is not None
            else f"its process closed its output during {what}"
        )


def _drain(stream: Any, tail: collections.deque[str], echo: bool, label: str) -> None:
    """Keep the tail of a host's stderr (the strategy's console output); never let the pipe fill up."""
    try:
        for raw in iter(stream.readline, b""):
            line = raw.decode("utf-8", errors="replace").rstrip("\n")
            tail.append(line)
            if echo:
                print(f"[{label}] {line}", flush=True, file=sys.stderr)
    except (OSError, ValueError):
        pass
    finally:
        with contextlib.suppress(OSError):
            stream.close()


def _kill(proc: subprocess.Popen[bytes]) -> None:
    """Kill a host process (and its process group, started with start_new_session) if it still runs."""
    if proc.poll() is not None:
        return
    try:
        os.killpg(proc.pid, 9)
    except (OSError, ProcessLookupError):
        with contextlib.suppress(OSError):
            proc.kill()
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=5.0)


@atexit.register
def _close_all() -> None:
    """No host outlives the interpreter."""
    for s in list(_LIVE):
        with contextlib.suppress(Exception):  # best effort at exit
            s.close()


def codes_of(decisions: Any) -> np.ndarray:
    """(n, 2) int32 [VCode, TCode] of a list of Decisions (a convenience for tests and tools)."""
    return np.array([[d.VCode, d.TCode] for d in decisions], np.int32).reshape(-1, 2)
