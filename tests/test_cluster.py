"""The Ray backend (search/ray_backend.py) on a local two-CPU Ray cluster on loopback, started and ended here.

Short real matches (match1v1, 100 cycles: long enough for the fish to reach the ball, so every match's ball
advance differs) with a field that mixes two parameter sets of the striker and the official demo, so every
chunk runs the multi-policy path. This process and the workers share one persistent compile cache folder
(module scope): each batch shape compiles once, in this process or on one of the workers, and the others
load it. Ray is the ``[cluster]`` extra; without it the module is skipped.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

# Ray's single-machine mode: every Ray process binds to and advertises 127.0.0.1 (read when Ray is imported).
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
ray = pytest.importorskip("ray", reason="Ray is the [cluster] extra: pip install -e '.[cluster]'")

import urwpg_jax  # noqa: E402  (XLA flags before jax)
from search.evaluate import match_keys, play, slot_inputs  # noqa: E402
from search.loading import Contestant, gain_space, load_strategy  # noqa: E402
from search.ray_backend import NICENESS_VAR, RayBackend  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore:os.fork:RuntimeWarning")  # Ray starts its processes (exec)

SECONDS = 10  # 100 cycles
MISSION = urwpg_jax.make("match1v1", total_seconds=SECONDS)
CYCLES = MISSION.total_cycles
# Slot 0 and slot 1 of 8 matches; every half of them (the chunk of each of 2 workers) mixes the striker
# (contestants 0, 1) and the demo (2) in both slots.
A8 = np.array([0, 2, 1, 2, 2, 0, 2, 1])
B8 = np.array([2, 0, 2, 1, 0, 2, 1, 2])


def _field() -> list[Contestant]:
    striker = load_strategy("striker", mission=MISSION)
    space = gain_space("striker", mission=MISSION)
    x = np.clip(space.default + 0.15 * (space.upper - space.lower), space.lower, space.upper)
    params = space.to_params(x[None])
    import jax

    tuned = Contestant(label="tuned", base="striker", policy=striker.policy,
                       params=jax.tree_util.tree_map(lambda a: np.asarray(a)[0], params), spec="tuned")
    return [striker, tuned, load_strategy("demo", mission=MISSION)]


FIELD = _field()


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A persistent compile cache for this module: this process and the workers (the same disk)."""
    import jax
    from jax._src import compilation_cache

    path = tmp_path_factory.mktemp("xla")
    jax.config.update("jax_compilation_cache_dir", str(path))
    compilation_cache.reset_cache()
    yield path
    jax.config.update("jax_compilation_cache_dir", None)
    compilation_cache.reset_cache()


@pytest.fixture(scope="module")
def cluster(cache_dir: Path) -> str:
    """A local Ray instance with 2 CPUs on 127.0.0.1; its address. Ended by the last test (and here)."""
    os.environ[NICENESS_VAR] = "0"  # the workers at this process's priority (Ray's default: +15)
    try:
        ray.init(num_cpus=2, include_dashboard=False, logging_level="warning")
    finally:
        del os.environ[NICENESS_VAR]
    address = ray.get_runtime_context().gcs_address
    assert address.startswith("127.0.0.1:"), address
    yield address
    ray.shutdown()


def _local(a: np.ndarray, b: np.ndarray, keys: np.ndarray, chunk: int | None = None) -> np.ndarray:
    return play(MISSION, FIELD, a, b, keys, CYCLES, chunk, ball_advance=True)


def test_ray_backend__same_scores_as_the_local_backend(cluster: str, cache_dir: Path) -> None:
    """Two workers, half the matches each, give the local run's goals and ball advance bit for bit."""
    keys = np.asarray(match_keys(3, 7, 8))
    local = _local(A8, B8, keys)  # one batch of 8 in this process
    with RayBackend(cache_dir=str(cache_dir)) as backend:
        infos = backend.workers()
        assert len(infos) == 2 and {i["devices"] for i in infos} == {1} and all(i["faithful"] for i in infos)
        assert backend.default_chunk(8) == 4
        seen: list[int] = []
        got = play(MISSION, FIELD, A8, B8, keys, CYCLES, ball_advance=True, backend=backend,
                   progress=seen.append)
        run = backend.last_run
        # The same matches as plain rollout calls (run_rollouts, an ES trainer's way): the multi-policies
        # travel pickled by value.
        calls = []
        for half in (slice(0, 4), slice(4, 8)):
            (p0, x0), (p1, x1) = slot_inputs(FIELD, A8[half]), slot_inputs(FIELD, B8[half])
            calls.append(((p0, p1), (x0, x1), keys[half], 4))
        again = np.concatenate(backend.run_rollouts(MISSION, calls, CYCLES, ball_advance=True))
    assert got.dtype == local.dtype and got.shape == (8, 4)
    np.testing.assert_array_equal(got, local)
    assert len(np.unique(local[:, 2])) >= 4  # the ball advance differs from match to match: a real comparison
    assert run["jobs"] == 2 and set(run["ran_on"].values()) == {i["pid"] for i in infos}  # one chunk each
    assert sorted(seen) == [4, 4] and run["duplicates"] == 0
    np.testing.assert_array_equal(again, local)


def _kill_mid_task(backend: RayBackend, worker: int, killed: dict) -> Callable[[int], None]:
    """A progress callback that, at the first result, waits until ``worker`` plays a chunk and kills its
    process (SIGKILL); it records the status it killed in ``killed`` and every size it was called with."""
    sizes: list[int] = []

    def progress(n: int) -> None:
        sizes.append(n)
        if killed:
            return
        t0 = time.monotonic()
        while True:
            st = backend.worker_status(worker)
            if st["running"] is not None:
                break
            assert time.monotonic() - t0 < 120, "the worker never started its next chunk"
            time.sleep(0.02)
        os.kill(st["pid"], signal.SIGKILL)
        killed.update(st)

    progress.sizes = sizes  # type: ignore[attr-defined]
    return progress


@pytest.mark.parametrize("ray_retries", [True, False], ids=["ray-restarts-the-worker", "driver-requeues"])
def test_ray_backend__killed_worker_chunk_runs_again_and_counts_once(cluster: str, cache_dir: Path,
                                                                      ray_retries: bool) -> None:
    """A worker killed mid-chunk: its chunk is played again in another process (by Ray on the restarted
    worker, or, with Ray's retries off, queued again by the driver for the other worker); every result
    arrives once and equals the local backend's."""
    a, b = np.tile(A8, 3), np.tile(B8, 3)
    keys = np.asarray(match_keys(5, 11, 24))
    local = _local(a, b, keys, chunk=8)  # the batch of 8 the first test compiled here
    opts = {} if ray_retries else {"max_restarts": 0, "max_task_retries": 0}
    with RayBackend(cache_dir=str(cache_dir), **opts) as backend:
        pids = [i["pid"] for i in backend.workers()]
        killed: dict = {}
        progress = _kill_mid_task(backend, 0, killed)
        got = play(MISSION, FIELD, a, b, keys, CYCLES, chunk=4, ball_advance=True, backend=backend,
                   progress=progress)
        run = backend.last_run
        workers_left = backend.num_workers
    assert killed["pid"] == pids[0]
    np.testing.assert_array_equal(got, local)
    assert progress.sizes == [4] * 6 and run["jobs"] == 6  # every chunk counted once
    assert run["duplicates"] == 0
    lost = killed["running"][1]  # the chunk worker 0 was playing when it was killed
    assert run["ran_on"][lost] != pids[0]
    if ray_retries:  # Ray restarted the worker (a new process) and ran its chunks there
        assert run["resubmitted"] == 0 and workers_left == 2
        assert run["ran_on"][lost] not in pids
    else:  # the driver gave them to the surviving worker
        assert run["resubmitted"] >= 1 and workers_left == 1
        assert run["ran_on"][lost] == pids[1]


def _tune_cli(out: Path, extra: list[str], generations: int) -> list[str]:
    return ["tune", "--mission", "match1v1", "--seconds", str(SECONDS), "--strategy", "parametric",
            "--opponent", "demo", "--popsize", "3", "--seeds", "1", "--final-seeds", "1", "--shaping", "0.1",
            "--generations", str(generations), "--seed", "4", "--no-progress", "--no-plots",
            "--out", str(out), *extra]


def _rows(out: Path) -> list[dict]:
    return [json.loads(x) for x in (out / "evaluations.jsonl").read_text().splitlines()]


def test_tune_cli__on_ray_resumes_and_equals_the_local_run(cluster: str, cache_dir: Path, tmp_path: Path,
                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """`urwpg tune --backend ray --address HOST:PORT` (a driver in its own process, stopped after one
    generation and run again) writes the same evaluations and held-out result as the local run."""
    from urwpg_jax.cli import main

    monkeypatch.setenv("URWPG_CACHE_DIR", str(cache_dir))  # the commands' cache: the module's folder
    local = tmp_path / "local"
    assert main(_tune_cli(local, [], 2)) == 0  # generations of 8 matches: the batch the first test compiled
    remote = tmp_path / "ray"
    env = {**os.environ, "URWPG_CACHE_DIR": str(cache_dir)}
    for generations in (1, 2):  # the second run resumes from the first one's checkpoint
        cmd = [sys.executable, "-m", "urwpg_jax.cli", *_tune_cli(remote, ["--backend", "ray", "--address",
                                                                          cluster], generations)]
        done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr[-3000:]
        assert "Ray backend: 2 workers" in done.stderr
        assert {r["generation"] for r in _rows(remote)} == set(range(generations))
    assert _rows(remote) == _rows(local)
    assert json.loads((remote / "final.json").read_text()) == json.loads((local / "final.json").read_text())
    assert (remote / "mean.json").read_text() == (local / "mean.json").read_text()


def _train_cli(out: Path, extra: list[str]) -> list[str]:
    return ["train", "--mission", "match1v1", "--seconds", str(SECONDS), "--popsize", "2", "--seeds", "2",
            "--eval-seeds", "1", "--hidden", "8", "--opponent", "demo", "--generations", "1", "--seed", "5",
            "--no-progress", "--no-plots", "--out", str(out), *extra]


def test_train_cli__on_ray_equals_the_local_run(cluster: str, cache_dir: Path, tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    """`urwpg train --backend ray` (a driver in its own process, its generation's matches cut into chunks
    for the two workers) writes the same generation record and policy as the local run."""
    from urwpg_jax.cli import main

    monkeypatch.setenv("URWPG_CACHE_DIR", str(cache_dir))
    local = tmp_path / "local"
    assert main(_train_cli(local, [])) == 0
    remote = tmp_path / "ray"
    env = {**os.environ, "URWPG_CACHE_DIR": str(cache_dir)}
    ray_args = ["--backend", "ray", "--address", cluster]
    cmd = [sys.executable, "-m", "urwpg_jax.cli", *_train_cli(remote, ray_args)]
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "Ray backend: 2 workers" in done.stderr

    def record(out: Path) -> dict:
        row = json.loads((out / "generations.jsonl").read_text().splitlines()[0])
        keys = ("generation", "fitness_mean", "fitness_max", "fitness_min", "grad_norm", "theta_norm", "eval")
        return {k: row[k] for k in keys}

    assert record(remote) == record(local) and record(local)["generation"] == 0
    with np.load(local / "policy.npz") as a, np.load(remote / "policy.npz") as b:
        assert sorted(a.files) == sorted(b.files)
        for k in a.files:
            np.testing.assert_array_equal(a[k], b[k])


def test_field_spec__policies_by_name_or_by_value_rebuilt_once_per_worker() -> None:
    """Registered strategies travel by name, other policies pickled by value; a worker rebuilds each once."""
    import threading

    from search.ray_backend import Rebuilder
    from urwpg_jax.policy import Policy, constant_policy

    odd = Contestant(label="odd", base="no_such_strategy", policy=constant_policy(3, 7), params=(),
                     spec="odd")
    backend = RayBackend()  # describing a field needs no cluster
    spec = backend.field_spec(MISSION, [*FIELD, odd])
    assert [r[0] for r in spec.policies] == ["name", "name", "value"] and spec.groups == (0, 0, 1, 2)
    assert spec.policies[:2] == (("name", "striker", None), ("name", "demo_1v1", None))
    assert backend.field_spec(MISSION, [*FIELD, odd]).digest == spec.digest  # the same field, the same key
    worker = Rebuilder()
    mission, field = worker.field(spec)
    assert field[0].policy is FIELD[0].policy  # rebuilt by name: the registered strategy itself
    assert field[3].policy is not odd.policy and field[3].policy.name == odd.policy.name  # by value
    assert worker.policy(spec.mission, spec.policies[2]) is field[3].policy  # once per worker
    assert worker.field(spec)[1] is field and mission.total_cycles == CYCLES
    import jax

    same = jax.tree_util.tree_map(lambda x, y: np.array_equal(np.asarray(x), np.asarray(y)),
                                  field[1].params, FIELD[1].params)
    assert all(jax.tree_util.tree_leaves(same))  # the tuned gains, as numpy arrays
    lock = threading.Lock()
    locked = Policy(name="locked", decide=lambda p, o, k, s: (lock, s))
    with pytest.raises(ValueError, match="'locked'.*neither by name.*nor pickled"):
        backend.policy_ref(MISSION, locked, "locked")


def _ray_processes() -> list[str]:
    """Command lines of this process's descendants that belong to Ray."""
    children: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(d.name))
    out, todo = [], [os.getpid()]
    while todo:
        for c in children.get(todo.pop(), []):
            todo.append(c)
            try:
                cmd = (Path("/proc") / str(c) / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
            if "/ray/" in cmd or cmd.startswith("ray::"):  # Ray's binaries, workers and scripts
                out.append(cmd)
    return out


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the process table from /proc")
def test_cluster__ends_and_leaves_nothing_running(cluster: str) -> None:
    assert _ray_processes()  # the local instance runs under this process
    ray.shutdown()
    t0 = time.monotonic()
    while _ray_processes() and time.monotonic() - t0 < 30:
        time.sleep(0.2)
    assert _ray_processes() == []
