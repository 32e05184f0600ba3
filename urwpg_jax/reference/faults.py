"""Strategy failures that stop a reference Match (shared by the Match and the strategy proxies)."""

from __future__ import annotations


class StrategyAbort(RuntimeError):  # noqa: N818  (it aborts the strategy, not an error class of ours)
    """Raised by ``GetDecision`` of a strategy that cannot go on: a strategy process that hung past its
    time limit, crashed, or answered with a wrong number of decisions. The message names the strategy.

    Unlike any other exception from ``GetDecision`` (which the original catches, keeping the team's previous
    decisions), :class:`~urwpg_jax.reference.match.Match` answers this with a ``StrategyError`` that holds the
    record of the cycles played, as it does for decisions the original has no treatment for.
    """
