"""The Ray backend: batched rollouts on the workers of a Ray cluster (``--backend ray``; see search.backend).

Each worker is a long-lived Ray actor (:class:`Worker`, one per ``cpus_per_worker`` CPUs of the cluster) that
starts JAX with the project's XLA flags (``import urwpg_jax`` first), optionally the persistent compile cache,
and keeps what it compiled: missions, policies and rollouts, so a worker compiles each batch shape once for a
whole search. The driver sends each worker self-describing, picklable jobs:

* the field, once per :meth:`RayBackend.run_chunks` call through the object store: the mission pickled by
  value (with a digest, the worker's cache key), each distinct policy by the name of its registered strategy
  or its ``.py`` file (rebuilt with the worker's code), or else pickled by value (cloudpickle: a learned or
  home-made policy), each contestant's parameters as numpy arrays and the index of its policy; nothing
  compiled travels;
* per chunk: the contestant index per slot, the keys, the match length and flags, and an id (run, index).

:meth:`RayBackend.run_rollouts` takes plain :func:`search.evaluate.rollout_scores` calls instead (a policy
and its batched parameters per slot, the keys), for callers that batch their own matches (ES training).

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

from .evaluate import Chunk, ProgressFn, play_chunk, rollout_scores
from .loading import Contestant, get_policy, policy_from_file

NICENESS_VAR = "RAY_worker_niceness"  # Ray's setting of its worker processes' niceness (default 15)
START_TIMEOUT_S = 600.0  # for all workers to import JAX and report (pending actors mean too few CPUs)
_LOST = (rex.RayActorError, rex.WorkerCrashedError, rex.ObjectLostError, rex.OwnerDiedError)


# ------------------------------------------------------------------------------------------------ job format
# A policy as a worker rebuilds it: ("name", base, None), a registered strategy name or an absolute .py path
# rebuilt with the worker's installed code, or ("value", sha256, blob), the Policy pickled by value
# (cloudpickle: its decide function and whatever it closes over). Workers cache one object per reference.
PolicyRef = tuple[str, str, "bytes | None"]


@dataclasses.dataclass(frozen=True)
class MissionRef:
    """A mission pickled by value (cloudpickle) and the sha256 of the pickle (the worker's cache key)."""

    digest: str
    blob: bytes


@dataclasses.dataclass(frozen=True)
class FieldSpec:
    """The mission and contestants of a batch of chunks, in a form a worker can rebuild (picklable, no JAX).

    Attributes:
      digest: of the mission, policies, groups and params (the worker caches the rebuilt field under it).
      mission: the mission. policies: one reference per distinct policy of the field, in the order of first
        appearance. groups: (K,) per contestant, the index of its policy. params: (K,) per contestant, its
        parameter pytree as numpy arrays. labels, bases, specs: (K,) per contestant.
    """

    digest: str
    mission: MissionRef
    policies: tuple[PolicyRef, ...]
    groups: tuple[int, ...]
    params: tuple[Any, ...]
    labels: tuple[str, ...]
    bases: tuple[str, ...]
    specs: tuple[str, ...]


@dataclasses.dataclass(frozen=True)
class ChunkJob:
    """One chunk of a field (:func:`search.evaluate.play_chunk`): ``run`` id and ``index`` (its idempotent job
    id), (B,) contestant indices per slot, (B, 2) uint32 keys, cycles and whether to measure the ball
    advance."""

    run: str
    index: int
    slots: tuple[np.ndarray, ...]
    keys: np.ndarray
    num_cycles: int
    ball_advance: bool


@dataclasses.dataclass(frozen=True)
class RolloutJob:
    """One :func:`search.evaluate.rollout_scores` call: a policy per slot, its per-match (batched) params as
    numpy arrays, (B, 2) uint32 keys; ``run``/``index`` as in :class:`ChunkJob`."""

    run: str
    index: int
    mission: MissionRef
    policies: tuple[PolicyRef, ...]
    params: tuple[Any, ...]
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


class Rebuilder:
    """A worker's caches: one mission object per mission digest and one policy object per (mission, policy
    reference), so the worker traces and compiles each (mission, policies, shape) once; and the last
    fields."""

    def __init__(self) -> None:
        self._missions: dict[str, Any] = {}
        self._policies: dict[tuple[str, str, str], Any] = {}
        self._fields: collections.OrderedDict[str, tuple[Any, list[Contestant]]] = collections.OrderedDict()

    def mission(self, ref: MissionRef) -> Any:
        m = self._missions.get(ref.digest)
        if m is None:
            m = self._missions[ref.digest] = cloudpickle.loads(ref.blob)
        return m

    def policy(self, mission_ref: MissionRef, ref: PolicyRef) -> Any:
        kind, key, blob = ref
        hit = self._policies.get((mission_ref.digest, kind, key))
        if hit is None:
            mission = self.mission(mission_ref)
            hit = rebuild_policy(key, mission) if kind == "name" else cloudpickle.loads(blob)
            self._policies[(mission_ref.digest, kind, key)] = hit
        return hit

    def field(self, spec: FieldSpec) -> tuple[Any, list[Contestant]]:
        hit = self._fields.get(spec.digest)
        if hit is not None:
            self._fields.move_to_end(spec.digest)
            return hit
        mission = self.mission(spec.mission)
        pols = [self.policy(spec.mission, r) for r in spec.policies]
        rows = zip(spec.labels, spec.bases, spec.groups, spec.params, spec.specs, strict=True)
        contestants = [Contestant(label=lab, base=base, policy=pols[g], params=p, spec=s)
                       for lab, base, g, p, s in rows]
        self._fields[spec.digest] = (mission, contestants)
        while len(self._fields) > 8:  # a tuning run makes a new field (new candidates) every generation
            self._fields.popitem(last=False)
        return mission, contestants


# ------------------------------------------------------------------------------------------------ the worker
def _with_device_count(flags: str, n: int) -> str:
    """``XLA_FLAGS`` with the host device count set to ``n`` (replacing one inherited from the driver)."""
    flags = re.sub(r"--xla_force_host_platform_device_count=\S+", "", flags)
    extra = [f"--xla_force_host_platform_device_count={n}"] if n > 1 else []
    return " ".join([*flags.split(), *extra])


@ray.remote(concurrency_groups={"control": 1})
class Worker:
    """A Ray actor that plays chunks (:meth:`run`) and rollouts (:meth:`rollout`), one at a time, and keeps
    everything it compiled.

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
        self._rebuild = Rebuilder()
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
        """Play one chunk of ``field``; its id, the result array and where it ran."""

        def play() -> np.ndarray:
            mission, contestants = self._rebuild.field(field)
            return play_chunk(mission, contestants, job.slots, job.keys, job.num_cycles, job.ball_advance)

        return self._timed(job.run, job.index, play)

    def rollout(self, job: RolloutJob) -> dict[str, Any]:
        """Play one :func:`search.evaluate.rollout_scores` call; as :meth:`run`."""

        def play() -> np.ndarray:
            mission = self._rebuild.mission(job.mission)
            pols = tuple(self._rebuild.policy(job.mission, r) for r in job.policies)
            if job.ball_advance:
                return rollout_scores(mission, pols, job.params, job.keys, job.num_cycles, ball_advance=True)
            return rollout_scores(mission, pols, job.params, job.keys, job.num_cycles)

        return self._timed(job.run, job.index, play)

    def _timed(self, run: str, index: int, play: Callable[[], Any]) -> dict[str, Any]:
        self._running = (run, index)
        t0, c0 = time.perf_counter(), os.times()
        try:
            res = np.asarray(play())
        finally:
            self._running = None
        self._done += 1
        c1 = os.times()
        return {"run": run, "index": index, "result": res, "pid": os.getpid(), "host": socket.gethostname(),
                "seconds": time.perf_counter() - t0,
                "cpu_seconds": (c1.user - c0.user) + (c1.system - c0.system)}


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
        self._missions: dict[int, tuple[Any, MissionRef]] = {}
        self._policy_refs: dict[tuple[int, int, str | None], tuple[Any, PolicyRef]] = {}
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
    def mission_ref(self, mission: Any) -> MissionRef:
        """The mission pickled by value (once per mission object)."""
        hit = self._missions.get(id(mission))
        if hit is None or hit[0] is not mission:  # the object is kept, so its id is not reused
            blob = cloudpickle.dumps(mission)
            hit = self._missions[id(mission)] = (mission, MissionRef(digest=_sha(blob), blob=blob))
        return hit[1]

    def policy_ref(self, mission: Any, policy: Any, base: str | None = None) -> PolicyRef:
        """How a worker rebuilds ``policy``: by name when ``base`` (a registered strategy or a ``.py`` file)
        gives this very policy here (a file: one of the same name), else by value.

        Raises:
          ValueError: a policy that cannot be pickled (the message says what to do).
        """
        key = (id(mission), id(policy), base)
        hit = self._policy_refs.get(key)
        if hit is not None and hit[0] is policy:
            return hit[1]
        ref: PolicyRef | None = None
        if base:
            path = base.endswith(".py")
            name = os.path.abspath(base) if path else base
            try:
                again = rebuild_policy(name, mission)
            except (ValueError, KeyError, FileNotFoundError):
                again = None
            if again is policy or (path and again is not None and again.name == policy.name):
                ref = ("name", name, None)
        if ref is None:
            try:
                blob = cloudpickle.dumps(policy)
            except Exception as exc:
                raise ValueError(f"ray backend: policy {getattr(policy, 'name', policy)!r} can be sent to "
                                 f"the workers neither by name (base {base!r}) nor pickled ({exc}); register "
                                 "it as a strategy or give it as a .py strategy file every worker can read"
                                 ) from exc
            ref = ("value", _sha(blob), blob)
        self._policy_refs[key] = (policy, ref)
        return ref

    def field_spec(self, mission: Any, contestants: Sequence[Contestant]) -> FieldSpec:
        """The picklable form of a field (see :class:`FieldSpec`); each distinct policy is referenced once."""
        pols: list[Any] = []
        refs: list[PolicyRef] = []
        groups: list[int] = []
        for c in contestants:
            k = next((i for i, p in enumerate(pols) if p is c.policy), len(pols))
            if k == len(pols):
                pols.append(c.policy)
                refs.append(self.policy_ref(mission, c.policy, c.base))
            groups.append(k)
        mref = self.mission_ref(mission)
        params = tuple(_numpy_tree(c.params) for c in contestants)
        digest = _sha(pickle.dumps((mref.digest, [r[:2] for r in refs], groups, params)))
        return FieldSpec(digest=digest, mission=mref, policies=tuple(refs), groups=tuple(groups),
                         params=params,
                         labels=tuple(c.label for c in contestants), bases=tuple(c.base for c in contestants),
                         specs=tuple(c.spec for c in contestants))

    def run_chunks(self, mission: Any, contestants: Sequence[Contestant], chunks: Sequence[Chunk],
                   num_cycles: int, ball_advance: bool = False, progress: ProgressFn | None = None
                   ) -> list[np.ndarray]:
        """Play every chunk on the workers; the results in chunk order (:func:`search.evaluate.run_chunks`).

        ``last_run`` records the jobs, where each ran (pid), how many were queued again, how many duplicate
        results were dropped, the wall time and the CPU time the workers spent on the counted chunks.
        """
        self.start()
        field_ref = ray.put(self.field_spec(mission, contestants))  # once per batch, not per chunk
        run_id = uuid.uuid4().hex
        jobs = [ChunkJob(run=run_id, index=i, slots=tuple(np.asarray(s, np.int64) for s in slots),
                         keys=np.asarray(keys), num_cycles=int(num_cycles), ball_advance=bool(ball_advance))
                for i, (slots, keys, _) in enumerate(chunks)]
        return self._dispatch(run_id, lambda actor, j: actor.run.remote(field_ref, jobs[j]),
                              [size for _, _, size in chunks], progress)

    def run_rollouts(self, mission: Any, calls: Sequence[tuple[tuple[Any, ...], tuple[Any, ...], Any, int]],
                     num_cycles: int, ball_advance: bool = False, progress: ProgressFn | None = None
                     ) -> list[np.ndarray]:
        """:func:`search.evaluate.rollout_scores` of every call ``(policies, batched params, keys, size)`` on
        the workers (one policy and its (B, ...) params per slot, (B,) keys, ``size`` the matches that count,
        for ``progress``); the results in call order. For callers with their own batching (ES training)."""
        self.start()
        mref = self.mission_ref(mission)
        run_id = uuid.uuid4().hex
        jobs = [RolloutJob(run=run_id, index=i, mission=mref,
                           policies=tuple(self.policy_ref(mission, p) for p in pols),
                           params=tuple(_numpy_tree(x) for x in params), keys=np.asarray(keys),
                           num_cycles=int(num_cycles), ball_advance=bool(ball_advance))
                for i, (pols, params, keys, _) in enumerate(calls)]
        return self._dispatch(run_id, lambda actor, j: actor.rollout.remote(jobs[j]),
                              [size for *_, size in calls], progress)

    def _dispatch(self, run_id: str, submit: Callable[[Any, int], Any], sizes: Sequence[int],
                  progress: ProgressFn | None) -> list[np.ndarray]:
        """Run jobs 0..len(sizes)-1 (``submit(actor, j)`` starts job j on a worker) on the live workers, a few
        queued on each; gather their results in order, each counted once, and requeue the jobs of lost
        workers."""
        n_jobs = len(sizes)
        pending = collections.deque(range(n_jobs))
        results: dict[int, np.ndarray] = {}
        ran_on: dict[int, int] = {}
        cpu = 0.0
        inflight: dict[Any, tuple[int, int]] = {}
        load = [0] * len(self._actors)
        resubmits: collections.Counter[int] = collections.Counter()
        duplicates = 0
        t0 = time.perf_counter()
        while len(results) < n_jobs:
            while pending:  # keep every live worker fed, least loaded first
                live = [w for w in range(len(self._actors)) if self._alive[w] and load[w] < self.inflight]
                if not live:
                    break
                w = min(live, key=lambda i: load[i])
                j = pending.popleft()
                if j in results:
                    continue
                inflight[submit(self._actors[w], j)] = (j, w)
                load[w] += 1
            if not inflight:
                raise RuntimeError(f"ray backend: every worker is gone with {n_jobs - len(results)} "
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
        self.last_run = {"run": run_id, "jobs": n_jobs, "ran_on": ran_on,
                         "resubmitted": int(sum(resubmits.values())), "duplicates": duplicates,
                         "seconds": time.perf_counter() - t0, "worker_cpu_seconds": cpu}
        return [results[j] for j in range(n_jobs)]
