"""The Ray backend: batched rollouts on the workers of a Ray cluster (``--backend ray``; see search.backend).

Each worker is a long-lived Ray actor (:class:`Worker`, one per ``cpus_per_worker`` CPUs of the cluster) that
starts JAX with the project's XLA flags (``import urwpg_jax`` first), optionally the persistent compile cache,
and keeps what it compiled: missions, policies and rollouts, so a worker compiles each batch shape once for a
whole search. The driver sends each worker self-describing, picklable jobs:

* the field, once per :meth:`RayBackend.run_chunks` call through the object store: the mission pickled by
  value (with a digest, the worker's cache key), each distinct policy by the name of its registered strategy
  or its ``.py`` file (rebuilt on the worker; nothing compiled travels), each contestant's parameters as
  numpy arrays and the index of its policy;
* per chunk: the contestant index per slot, the keys, the match length and flags, and an id (run, index).

Why the results are exactly the local ones: every match has its own key, matches never interact, and the
worker plays a chunk with the same code as the driver would (:func:`search.evaluate.play_chunk`) under the
same XLA flags on the same platform (the driver checks the worker's jax and urwpg-jax versions and flags).

Faults: an actor whose process dies is restarted by Ray (``max_restarts``) and its unfinished tasks are run
again (``max_task_retries``); a task whose worker is gone for good goes back into the queue for another
worker (at most ``max_resubmits`` times). Results are keyed by their job id and counted once, so a job that
ran twice is not counted twice. A driver that is stopped loses only the generation in flight: ``urwpg tune``
resumes from its checkpoint with the same ``--out``.
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import hashlib
import math
import os
import pickle
import re
import socket
import sys
import time
import uuid
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import ray
from ray import cloudpickle
from ray import exceptions as rex

from .evaluate import Chunk, ProgressFn, play_chunk
from .loading import Contestant, get_policy, policy_from_file

NICENESS_VAR = "RAY_worker_niceness"  # Ray's setting of its worker processes' niceness (default 15)
START_TIMEOUT_S = 600.0  # for all workers to import JAX and report (pending actors mean too few CPUs)
_LOST = (rex.RayActorError, rex.WorkerCrashedError, rex.ObjectLostError, rex.OwnerDiedError)


# ------------------------------------------------------------------------------------------------ job format
@dataclasses.dataclass(frozen=True)
class FieldSpec:
    """The mission and contestants of a batch of jobs, in a form a worker can rebuild (picklable, no JAX).

    Attributes:
      digest: of everything below (the worker caches the rebuilt field under it).
      mission_blob, mission_digest: the mission pickled by value (cloudpickle) and its sha256.
      bases: one per distinct policy of the field, in the order of first appearance: a registered strategy
        name or an absolute ``.py`` path, from which the worker rebuilds the policy.
      groups: (K,) per contestant, the index of its policy in ``bases``.
      params: (K,) per contestant, its parameter pytree as numpy arrays.
      labels, specs: (K,) per contestant (for messages).
    """

    digest: str
    mission_blob: bytes
    mission_digest: str
    bases: tuple[str, ...]
    groups: tuple[int, ...]
    params: tuple[Any, ...]
    labels: tuple[str, ...]
    specs: tuple[str, ...]


@dataclasses.dataclass(frozen=True)
class ChunkJob:
    """One batched rollout call: ``run`` id and ``index`` (its idempotent job id), (B,) contestant indices per
    slot, (B, 2) uint32 keys, cycles and whether to measure the ball advance."""

    run: str
    index: int
    slots: tuple[np.ndarray, ...]
    keys: np.ndarray
    num_cycles: int
    ball_advance: bool


def rebuild_policy(base: str, mission: Any) -> Any:
    """The policy of a contestant whose ``base`` is a registered strategy name or a ``.py`` strategy file."""
    if base.endswith(".py"):
        return policy_from_file(base, mission.params.field)
    return get_policy(base, mission=mission)


def _numpy_tree(tree: Any) -> Any:
    import jax

    return jax.tree_util.tree_map(np.asarray, tree)


def _sha(blob: bytes) -> str:
    return hashlib.sha256(blob).hexdigest()


# ------------------------------------------------------------------------------------------------ the worker
def _with_device_count(flags: str, n: int) -> str:
    """``XLA_FLAGS`` with the host device count set to ``n`` (replacing one inherited from the driver)."""
    flags = re.sub(r"--xla_force_host_platform_device_count=\S+", "", flags)
    extra = [f"--xla_force_host_platform_device_count={n}"] if n > 1 else []
    return " ".join([*flags.split(), *extra])


@ray.remote(concurrency_groups={"control": 1})
class Worker:
    """A Ray actor that plays chunks (:meth:`run`, one at a time) and keeps everything it compiled.

    Args (settings dict): ``cpus`` host devices to split each batch across (the actor's CPUs), ``platform``
    the JAX platform of the driver, ``cache_dir`` the persistent compile cache folder (None: the worker's
    own default, ``off``: none), ``fast_math`` the driver's ``URWPG_FAST_MATH``.
    """

    def __init__(self, settings: dict[str, Any]) -> None:
        if "jax" in sys.modules:
            raise RuntimeError("this Ray worker process had already imported JAX, so the XLA flags urwpg_jax "
                               "sets would not apply; start workers in fresh processes")
        os.environ["XLA_FLAGS"] = _with_device_count(os.environ.get("XLA_FLAGS", ""), int(settings["cpus"]))
        os.environ["JAX_PLATFORMS"] = settings["platform"]
        if settings.get("fast_math"):
            os.environ["URWPG_FAST_MATH"] = "1"
        else:
            os.environ.pop("URWPG_FAST_MATH", None)
        import urwpg_jax  # noqa: F401  (the XLA flags, before JAX starts)
        from urwpg_jax import compile_cache

        cache = settings.get("cache_dir")
        self._cache = None if cache == "off" else compile_cache.enable(cache)
        self._missions: dict[str, Any] = {}
        self._policies: dict[tuple[str, tuple[str, ...]], tuple[Any, ...]] = {}
        self._fields: collections.OrderedDict[str, tuple[Any, list[Contestant]]] = collections.OrderedDict()
        self._running: tuple[str, int] | None = None
        self._done = 0

    @ray.method(concurrency_group="control")
    def info(self) -> dict[str, Any]:
        """Who and what this worker is (the driver checks the versions and flags against its own)."""
        import jax

        import urwpg_jax
        from urwpg_jax import _xla_setup

        flags = os.environ.get("XLA_FLAGS", "")
        return {"pid": os.getpid(), "host": socket.gethostname(), "python": sys.version.split()[0],
                "jax": jax.__version__, "urwpg_jax": urwpg_jax.__version__,
                "devices": len(jax.local_devices()), "platform": jax.default_backend(),
                "faithful": all(f in flags for f in _xla_setup.FAITHFUL_FLAGS),
                "cache_dir": None if self._cache is None else str(self._cache)}

    @ray.method(concurrency_group="control")
    def status(self) -> dict[str, Any]:
        """The job running now (``(run, index)`` or None) and the number done, answered while one runs."""
        return {"pid": os.getpid(), "running": self._running, "done": self._done}

    def run(self, field: FieldSpec, job: ChunkJob) -> dict[str, Any]:
        """Play one chunk; returns its id, the result array and where it ran."""
        self._running = (job.run, job.index)
        t0, c0 = time.perf_counter(), os.times()
        try:
            mission, contestants = self._field(field)
            res = np.asarray(play_chunk(mission, contestants, job.slots, job.keys, job.num_cycles,
                                        job.ball_advance))
        finally:
            self._running = None
        self._done += 1
        c1 = os.times()
        return {"run": job.run, "index": job.index, "result": res, "pid": os.getpid(),
                "host": socket.gethostname(), "seconds": time.perf_counter() - t0,
                "cpu_seconds": (c1.user - c0.user) + (c1.system - c0.system)}

    def _field(self, field: FieldSpec) -> tuple[Any, list[Contestant]]:
        hit = self._fields.get(field.digest)
        if hit is not None:
            self._fields.move_to_end(field.digest)
            return hit
        mission = self._missions.get(field.mission_digest)
        if mission is None:  # one object per mission: the compiled rollouts are cached on its identity
            mission = self._missions[field.mission_digest] = cloudpickle.loads(field.mission_blob)
        key = (field.mission_digest, field.bases)
        pols = self._policies.get(key)
        if pols is None:  # one object per policy, as on the driver, so multi-policies and compiles are reused
            pols = self._policies[key] = tuple(rebuild_policy(b, mission) for b in field.bases)
        rows = zip(field.labels, field.groups, field.params, field.specs, strict=True)
        contestants = [Contestant(label=lab, base=field.bases[g], policy=pols[g], params=p, spec=s)
                       for lab, g, p, s in rows]
        self._fields[field.digest] = (mission, contestants)
        while len(self._fields) > 8:  # a tuning run makes a new field (new candidates) every generation
            self._fields.popitem(last=False)
        return mission, contestants


# ------------------------------------------------------------------------------------------------ the driver
class RayBackend:
    """Batched rollouts on a Ray cluster (see the module docstring).

    Args:
      address: the cluster: None (``$RAY_ADDRESS`` if set, else a new local Ray instance on this machine,
        ended by :meth:`close`), ``auto`` (the cluster started here with ``ray start``, or
        ``$RAY_ADDRESS``) or ``HOST:PORT`` of a head node. If this process is already connected to Ray,
        that connection is used.
      workers: worker actors (default: as many as the cluster's CPUs allow, ``cpus_per_worker`` each).
      cpus_per_worker: CPUs per worker; a worker splits each batch across that many host devices.
      cache_dir: the workers' persistent compile cache folder: None (``$URWPG_CACHE_DIR`` of the driver if
        set, else each worker's default ``~/.cache/urwpg-jax/xla``), a folder (shared by workers on one
        disk), or ``off``.
      chunks_per_worker: :meth:`default_chunk` cuts n matches into this many chunks per worker.
      inflight: tasks queued on a worker at a time (2: the next chunk waits on the worker, not the driver).
      max_restarts, max_task_retries: Ray's restarts of a dead worker and retries of its unfinished tasks.
      max_resubmits: times a job whose worker is gone is queued again for another worker.
      announce: called with a line saying where the workers are, once they have started.
    """

    name = "ray"

    def __init__(self, address: str | None = None, workers: int | None = None, cpus_per_worker: int = 1,
                 cache_dir: str | None = None, chunks_per_worker: int = 1, inflight: int = 2,
                 max_restarts: int = 2, max_task_retries: int = 2, max_resubmits: int = 3,
                 announce: Callable[[str], None] | None = None) -> None:
        for name, v, lo in (("workers", workers, 1), ("cpus_per_worker", cpus_per_worker, 1),
                            ("chunks_per_worker", chunks_per_worker, 1), ("inflight", inflight, 1),
                            ("max_restarts", max_restarts, 0), ("max_task_retries", max_task_retries, 0),
                            ("max_resubmits", max_resubmits, 0)):
            if v is not None and (not isinstance(v, int) or v < lo):
                raise ValueError(f"ray backend: {name} = {v!r} must be an int >= {lo}")
        self.address, self.requested_workers = address, workers
        self.cpus_per_worker, self.chunks_per_worker = cpus_per_worker, chunks_per_worker
        self.inflight, self.max_resubmits = inflight, max_resubmits
        self.max_restarts, self.max_task_retries = max_restarts, max_task_retries
        from urwpg_jax.compile_cache import OFF_VALUES

        cache = cache_dir if cache_dir is not None else os.environ.get("URWPG_CACHE_DIR")
        if cache is not None:  # "off" (any of the cache's off words), or a folder the workers can reach
            off = cache.strip().lower() in OFF_VALUES
            cache = "off" if off else os.path.abspath(os.path.expanduser(cache))
        self.cache_dir = cache
        self._owns_ray = False
        self._actors: list[Any] = []
        self._alive: list[bool] = []
        self._info: list[dict[str, Any]] = []
        self._missions: dict[int, tuple[Any, bytes, str]] = {}
        self._checked: set[tuple[int, tuple[str, ...]]] = set()
        self.last_run: dict[str, Any] = {}
        self._announce = announce

    # -------------------------------------------------------------------------------------------- lifecycle
    def start(self) -> RayBackend:
        """Connect to the cluster and start the workers (idempotent; the first run does it anyway)."""
        if self._actors:
            return self
        import jax

        import urwpg_jax

        self._connect()
        cpus = float(ray.cluster_resources().get("CPU", 0))
        n = self.requested_workers or max(1, int(cpus // self.cpus_per_worker))
        if n * self.cpus_per_worker > cpus:
            raise ValueError(f"ray backend: {n} workers x {self.cpus_per_worker} CPUs do not fit the "
                             f"cluster's {cpus:g} CPUs; lower --workers or add worker nodes (ray start "
                             "--address ...)")
        settings = {"cpus": self.cpus_per_worker, "platform": jax.default_backend(),
                    "cache_dir": self.cache_dir, "fast_math": os.environ.get("URWPG_FAST_MATH") == "1"}
        opts = {"num_cpus": self.cpus_per_worker, "max_restarts": self.max_restarts,
                "max_task_retries": self.max_task_retries, "scheduling_strategy": "SPREAD"}
        self._actors = [Worker.options(**opts).remote(settings) for _ in range(n)]
        self._alive = [True] * n
        try:
            self._info = ray.get([a.info.remote() for a in self._actors], timeout=START_TIMEOUT_S)
        except rex.GetTimeoutError as exc:
            self.close()
            raise ValueError(f"ray backend: {n} workers did not all start within {START_TIMEOUT_S:.0f} s; "
                             "the cluster may lack free CPUs (see `ray status`)") from exc
        except rex.RayActorError as exc:
            self.close()
            raise ValueError(f"ray backend: a worker failed to start ({exc}); check that urwpg-jax is "
                             "installed on every worker machine") from exc
        mine = {"jax": jax.__version__, "urwpg_jax": urwpg_jax.__version__,
                "faithful": os.environ.get("URWPG_FAST_MATH") != "1"}
        for inf in self._info:
            bad = [f"{k} {inf[k]} (driver: {v})" for k, v in mine.items() if inf[k] != v]
            if bad:
                self.close()
                raise ValueError(f"ray backend: the worker on {inf['host']} differs from the driver: "
                                 f"{', '.join(bad)}; install the same urwpg-jax and jax everywhere, or "
                                 "results would not be the local ones")
        if self._announce is not None:
            hosts = collections.Counter(i["host"] for i in self._info)
            where = ", ".join(f"{k} on {h}" for h, k in hosts.items())
            self._announce(f"Ray backend: {n} workers ({where}), {self.cpus_per_worker} CPU each, "
                           f"jax {jax.__version__}")
        return self

    def _connect(self) -> None:
        if ray.is_initialized():
            return
        address = self.address or os.environ.get("RAY_ADDRESS") or "local"
        kw: dict[str, Any] = {"logging_level": "warning"}
        saved = os.environ.get(NICENESS_VAR)
        if address == "local":  # a throwaway instance on this machine (ended by close())
            kw["include_dashboard"] = False
            # Ray lowers its workers' priority by 15 niceness levels; here they are the computation, so they
            # keep the driver's (on a shared machine the lowered ones get almost no CPU). Read by the raylet.
            os.environ.setdefault(NICENESS_VAR, "0")
        try:
            ray.init(address=address, **kw)
        except ConnectionError as exc:
            raise ValueError(f"ray backend: cannot connect to a Ray cluster at {address!r} ({exc}); start "
                             "one with `ray start --head` (see docs/cluster.md) or give --address HOST:PORT"
                             ) from exc
        finally:
            if saved is None:
                os.environ.pop(NICENESS_VAR, None)
        self._owns_ray = True

    def close(self) -> None:
        """End the workers (and the Ray instance, if this backend started it)."""
        for a in self._actors:
            with contextlib.suppress(Exception):  # already gone
                ray.kill(a, no_restart=True)
        self._actors, self._alive, self._info = [], [], []
        if self._owns_ray and ray.is_initialized():
            ray.shutdown()
        self._owns_ray = False

    def __enter__(self) -> RayBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def num_workers(self) -> int:
        """Live workers (starts them if needed)."""
        self.start()
        return sum(self._alive)

    def workers(self) -> list[dict[str, Any]]:
        """Each worker's :meth:`Worker.info` (pid, host, versions, devices, cache folder) at start."""
        self.start()
        return list(self._info)

    def worker_status(self, i: int) -> dict[str, Any]:
        """Worker i's :meth:`Worker.status`, answered while it plays a chunk."""
        return ray.get(self._actors[i].status.remote())

    def describe(self) -> dict[str, Any]:
        self.start()
        return {"backend": "ray", "workers": self.num_workers, "cpus_per_worker": self.cpus_per_worker,
                "hosts": sorted({i["host"] for i in self._info})}

    def default_chunk(self, n: int) -> int | None:
        """Matches per chunk for n matches: an equal share per worker (``chunks_per_worker`` each)."""
        return max(1, math.ceil(n / (self.num_workers * self.chunks_per_worker)))

    # -------------------------------------------------------------------------------------------- jobs
    def field_spec(self, mission: Any, contestants: Sequence[Contestant]) -> FieldSpec:
        """The picklable form of a field (see :class:`FieldSpec`).

        Raises:
          ValueError: a contestant whose policy a worker could not rebuild from its base.
        """
        hit = self._missions.get(id(mission))
        if hit is None or hit[0] is not mission:
            blob = cloudpickle.dumps(mission)
            hit = self._missions[id(mission)] = (mission, blob, _sha(blob))
        _, blob, m_digest = hit
        pols: list[Any] = []
        bases: list[str] = []
        groups: list[int] = []
        for c in contestants:
            k = next((i for i, p in enumerate(pols) if p is c.policy), len(pols))
            if k == len(pols):
                pols.append(c.policy)
                bases.append(os.path.abspath(c.base) if c.base.endswith(".py") else c.base)
            groups.append(k)
        self._check_rebuild(mission, contestants, pols, bases, groups)
        params = tuple(_numpy_tree(c.params) for c in contestants)
        rest = (m_digest, tuple(bases), tuple(groups), params)
        return FieldSpec(digest=_sha(pickle.dumps(rest)), mission_blob=blob, mission_digest=m_digest,
                         bases=tuple(bases), groups=tuple(groups), params=params,
                         labels=tuple(c.label for c in contestants), specs=tuple(c.spec for c in contestants))

    def _check_rebuild(self, mission: Any, contestants: Sequence[Contestant], pols: list[Any],
                       bases: list[str], groups: list[int]) -> None:
        key = (id(mission), tuple(bases))
        if key in self._checked:
            return
        for k, (pol, base) in enumerate(zip(pols, bases, strict=True)):
            who = contestants[groups.index(k)]
            try:
                again = rebuild_policy(base, mission)
            except (ValueError, KeyError, FileNotFoundError) as exc:
                raise ValueError(f"ray backend: contestant {who.label!r}: a worker rebuilds its policy from "
                                 f"{base!r}, which fails ({exc}); on Ray play registered strategies, tuned "
                                 "gains files or .py strategy files every worker can read") from exc
            if again is not pol and getattr(again, "name", None) != getattr(pol, "name", None):
                raise ValueError(f"ray backend: contestant {who.label!r}: its policy {pol.name!r} is not "
                                 f"the one {base!r} names ({again.name!r}), so a worker would play another "
                                 "policy")
        self._checked.add(key)

    def run_chunks(self, mission: Any, contestants: Sequence[Contestant], chunks: Sequence[Chunk],
                   num_cycles: int, ball_advance: bool = False, progress: ProgressFn | None = None
                   ) -> list[np.ndarray]:
        """Play every chunk on the workers; the results in chunk order (:func:`search.evaluate.run_chunks`).

        ``last_run`` records the jobs, where each ran (pid), how many were queued again, how many duplicate
        results were dropped, the wall time and the CPU time the workers spent on the counted chunks.
        """
        self.start()
        field_ref = ray.put(self.field_spec(mission, contestants))
        run_id = uuid.uuid4().hex
        jobs = [ChunkJob(run=run_id, index=i, slots=tuple(np.asarray(s, np.int64) for s in slots),
                         keys=np.asarray(keys), num_cycles=int(num_cycles), ball_advance=bool(ball_advance))
                for i, (slots, keys, _) in enumerate(chunks)]
        sizes = [size for _, _, size in chunks]
        pending = collections.deque(range(len(jobs)))
        results: dict[int, np.ndarray] = {}
        ran_on: dict[int, int] = {}
        cpu = 0.0
        inflight: dict[Any, tuple[int, int]] = {}
        load = [0] * len(self._actors)
        resubmits = collections.Counter()
        duplicates = 0
        t0 = time.perf_counter()
        while len(results) < len(jobs):
            while pending:  # keep every live worker fed, least loaded first
                live = [w for w in range(len(self._actors)) if self._alive[w] and load[w] < self.inflight]
                if not live:
                    break
                w = min(live, key=lambda i: load[i])
                j = pending.popleft()
                if j in results:
                    continue
                inflight[self._actors[w].run.remote(field_ref, jobs[j])] = (j, w)
                load[w] += 1
            if not inflight:
                raise RuntimeError(f"ray backend: every worker is gone with {len(jobs) - len(results)} "
                                   "chunks left; see `ray status` and the worker logs")
            done, _ = ray.wait(list(inflight), num_returns=1)
            for ref in done:
                j, w = inflight.pop(ref)
                load[w] -= 1
                try:
                    out = ray.get(ref)
                except rex.RayTaskError as exc:  # the job itself failed: the same on any worker, so no retry
                    raise exc.as_instanceof_cause() from None
                except _LOST as exc:  # Ray's own retries are spent: the worker is gone; another one plays it
                    if isinstance(exc, rex.ActorDiedError):
                        self._alive[w] = False
                    resubmits[j] += 1
                    if resubmits[j] > self.max_resubmits:
                        raise RuntimeError(f"ray backend: chunk {j} lost its worker {resubmits[j]} times "
                                           f"({type(exc).__name__}: {exc})") from exc
                    pending.appendleft(j)
                    continue
                if out["run"] != run_id or out["index"] != j:
                    raise RuntimeError(f"ray backend: worker answered job {out['run']}/{out['index']} for "
                                       f"{run_id}/{j}")
                if j in results:  # a job that ran twice (queued again after a worker was lost) counts once
                    duplicates += 1
                    continue
                results[j], ran_on[j] = out["result"], out["pid"]
                cpu += out["cpu_seconds"]
                if progress is not None:
                    progress(sizes[j])
        self.last_run = {"run": run_id, "jobs": len(jobs), "ran_on": ran_on,
                         "resubmitted": int(sum(resubmits.values())), "duplicates": duplicates,
                         "seconds": time.perf_counter() - t0, "worker_cpu_seconds": cpu}
        return [results[j] for j in range(len(jobs))]
