"""Where the batched rollouts of tuning, tournaments and training run: in this process, or on a Ray cluster.

The search code already cuts its work into batched rollout calls ("chunks": a generation's candidates x
opponents x seeds x sides, a tournament's pairs x sides x seeds, a ranking's entrants x seeds; see
:func:`search.evaluate.play` and :func:`search.solo.play_solo`). A backend decides where each chunk runs and
hands the results back in order:

* :class:`LocalBackend` plays them here, one after the other: exactly what ``backend=None`` does.
* :class:`search.ray_backend.RayBackend` plays them on the workers of a Ray cluster, each worker a long-lived
  Ray actor that keeps its compiled rollouts (and the persistent compile cache where workers share a disk).
  Matches never interact and every match carries its own key, so the results are the local backend's,
  bit for bit.

A backend is passed as ``backend=`` to :class:`~search.evaluate.MatchEvaluator`,
:class:`~search.solo.SoloEvaluator`, :func:`~search.tournament.simulator_play_fn`,
:func:`~search.solo.simulator_solo_play_fn`, :func:`~search.evaluate.play` and
:func:`~search.solo.play_solo`; anything else that plays a batch of matches (an ES training step: a
generation of perturbation-matches) does the same through :func:`search.evaluate.play` or, for its own
chunking, :func:`search.evaluate.run_chunks`. The interface a backend provides:

* ``run_chunks(mission, contestants, chunks, num_cycles, ball_advance, progress) -> list[np.ndarray]``:
  :func:`search.evaluate.play_chunk` of every chunk, in order (``progress(size)`` as each is in);
* ``run_rollouts(mission, calls, num_cycles, ball_advance, progress) -> list[np.ndarray]``: the same for
  plain :func:`search.evaluate.rollout_scores` calls ``(policies, batched params, keys, size)``, for code
  that batches its own matches (the ES trainer's candidates x opponents x seeds);
* ``default_chunk(n) -> int | None``: matches per chunk when the caller gives none (None: all in one);
* ``describe() -> dict`` (for run records) and ``close()`` (also a context manager).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np

from . import evaluate
from .evaluate import Chunk, ProgressFn, run_chunks
from .loading import Contestant

BACKENDS = ("local", "ray")
# A rollout call: (policies, params, keys, size) = one policy per slot, its per-match params with a leading B
# axis, (B,) keys, and how many of the B matches count (for progress).
RolloutCall = tuple[tuple[Any, ...], tuple[Any, ...], Any, int]
INSTALL_HINT = "pip install 'urwpg-jax[cluster]' (or pip install ray)"


class Backend(Protocol):
    """What :func:`search.evaluate.run_chunks` needs of a backend (see the module docstring)."""

    name: str

    def default_chunk(self, n: int) -> int | None: ...

    def run_chunks(self, mission: Any, contestants: Sequence[Contestant], chunks: Sequence[Chunk],
                   num_cycles: int, ball_advance: bool = False, progress: ProgressFn | None = None
                   ) -> list[np.ndarray]: ...

    def run_rollouts(self, mission: Any, calls: Sequence[RolloutCall], num_cycles: int,
                     ball_advance: bool = False, progress: ProgressFn | None = None) -> list[np.ndarray]: ...

    def describe(self) -> dict[str, Any]: ...

    def close(self) -> None: ...

    def __enter__(self) -> Backend: ...

    def __exit__(self, *exc: object) -> None: ...


class LocalBackend:
    """Every chunk in this process, in order (the same as passing no backend)."""

    name = "local"

    def default_chunk(self, n: int) -> int | None:
        return None

    def run_chunks(self, mission: Any, contestants: Sequence[Contestant], chunks: Sequence[Chunk],
                   num_cycles: int, ball_advance: bool = False, progress: ProgressFn | None = None
                   ) -> list[np.ndarray]:
        return run_chunks(mission, contestants, chunks, num_cycles, ball_advance, progress, backend=None)

    def run_rollouts(self, mission: Any, calls: Sequence[RolloutCall], num_cycles: int,
                     ball_advance: bool = False, progress: ProgressFn | None = None) -> list[np.ndarray]:
        out = []
        for policies, params, keys, size in calls:
            if ball_advance:
                out.append(evaluate.rollout_scores(mission, tuple(policies), tuple(params), keys, num_cycles,
                                                   ball_advance=True))
            else:
                out.append(evaluate.rollout_scores(mission, tuple(policies), tuple(params), keys, num_cycles))
            if progress is not None:
                progress(size)
        return out

    def describe(self) -> dict[str, Any]:
        return {"backend": "local"}

    def close(self) -> None:
        pass

    def __enter__(self) -> LocalBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def make_backend(name: str = "local", address: str | None = None, workers: int | None = None,
                 **options: Any) -> Any:
    """A backend by name: ``local`` or ``ray`` (see :class:`search.ray_backend.RayBackend` for ``address``,
    ``workers`` and the other options).

    Raises:
      ValueError: an unknown name; ``ray`` without Ray installed (says how to install it); options that only
        apply to Ray given with the local backend.
    """
    if name == "local":
        if address is not None or workers is not None:
            raise ValueError("--address and --workers apply to --backend ray only; add --backend ray or "
                             "drop them")
        return LocalBackend()
    if name != "ray":
        raise ValueError(f"unknown backend {name!r}; choose one of {', '.join(BACKENDS)}")
    try:
        from .ray_backend import RayBackend
    except ImportError as exc:
        raise ValueError(f"--backend ray needs Ray, which is not installed ({exc}); install it with "
                         f"{INSTALL_HINT} on the driver and on every worker machine") from exc
    return RayBackend(address=address, workers=workers, **options)
