"""Text reports and plots of searches and tournaments (matplotlib, Agg backend, imported lazily)."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from .gains import GainSpace


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")  # headless
    import matplotlib.pyplot as plt

    return plt


def _fmt_stats(s: dict[str, Any]) -> str:
    if s.get("measure_name"):  # a one-team mission: the "goal difference" is the mean measure
        return (f"{s['measure_name']} {s['goal_diff']:.3f} +- {1.96 * s['goal_diff_se']:.3f} (95%) over "
                f"{s['n_matches']} runs")
    return (
        f"goal diff {s['goal_diff']:+.3f} +- {1.96 * s['goal_diff_se']:.3f} (95%), win {s['win_rate']:.1%} "
        f"draw {s['draw_rate']:.1%} loss {s['loss_rate']:.1%}, goals {s['goals_for']:.2f}:"
        f"{s['goals_against']:.2f} over {s['n_matches']} matches"
    )


def tune_report(result: Any, space: GainSpace, config: dict[str, Any]) -> str:
    """A short text report of a search (settings, loss per generation, held-out result, tuned gains)."""
    st, run = config["settings"], config.get("run", {})
    lines = [
        f"urwpg tune: strategy {config['strategy']}",
        f"  run: {run}",
        f"  settings: {st}",
        f"  loss = {config['loss']} (minimised): "
        + (f"minus mean {run['measure']} per run" if run.get("measure") else
           "minus mean goal difference per match (candidate minus opponent)")
        + (f" and minus {st['shaping']:g} x mean progress (in [-1, 1])" if st.get("shaping") else ""),
        f"  generations done: {result.generations_done}",
        "",
    ]
    if result.history:
        lines.append("  gen  pop-min  pop-median  mean-loss  mean-win  sigma")
        for h in result.history:
            lines.append(
                f"  {h['generation']:3d}  {h['loss_min']:7.3f}  {h['loss_median']:10.3f}  "
                f"{h['mean_loss']:9.3f}  {h['mean_win_rate']:8.1%}  {h['sigma']:.3f}"
            )
        lines.append("")
    if result.final:
        lines.append(
            "Held-out re-evaluation (same seeds for all three; the answer is the distribution mean):"
        )
        for name in ("default", "mean", "best"):
            lines.append(f"  {name:8s} {_fmt_stats(result.final[name])}")
        lines.append("")
    lines.append("Tuned gains (mean.json), default, bounds:")
    for n, d, m, lo, up in zip(
        space.names, space.default, result.mean, space.lower, space.upper, strict=True
    ):
        lines.append(f"  {n:32s} {m:12.5g}  (default {d:.5g}, bounds [{lo:.5g}, {up:.5g}])")
    lines.append(f"\nLoad for play / tournament / compat: {os.path.join(result.out_dir, 'mean.json')}")
    return "\n".join(lines) + "\n"


def tune_plots(result: Any, space: GainSpace, out_dir: str) -> None:
    """fitness.png (loss per generation: population band, its best, the distribution mean) and gains.png
    (tuned mean and best against the defaults, each as a fraction of its bounds)."""
    plt = _pyplot()
    h = result.history
    if h:
        g = np.array([r["generation"] for r in h])
        fig, ax = plt.subplots(figsize=(7, 4))
        ax.fill_between(
            g, [r["loss_min"] for r in h], [r["loss_max"] for r in h], alpha=0.2, label="population min..max"
        )
        ax.plot(g, [r["loss_median"] for r in h], lw=1, label="population median")
        ax.plot(g, [r["mean_loss"] for r in h], "o-", lw=2, label="distribution mean")
        ax.set_xlabel("generation")
        ax.set_ylabel("loss = -goal difference per match")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.legend(loc="best", fontsize=8)
        ax.set_title("CMA-ES fitness per generation (lower is better)")
        fig.tight_layout()
        fig.savefig(os.path.join(out_dir, "fitness.png"), dpi=110)
        plt.close(fig)
    span = np.where(space.upper > space.lower, space.upper - space.lower, 1.0)
    unit = lambda x: (np.asarray(x) - space.lower) / span  # noqa: E731
    n = space.dim
    fig, ax = plt.subplots(figsize=(7, max(2.5, 0.28 * n + 1)))
    y = np.arange(n)
    ax.scatter(unit(space.default), y, marker="s", label="default", zorder=3)
    ax.scatter(unit(result.mean), y, marker="o", label="tuned (mean)", zorder=4)
    ax.scatter(unit(result.best), y, marker="x", label="best candidate", zorder=2)
    ax.set_yticks(y, space.names, fontsize=7)
    ax.set_xlim(-0.05, 1.05)
    ax.set_xlabel("position within bounds (0 = lower, 1 = upper)")
    ax.invert_yaxis()
    ax.legend(loc="best", fontsize=8)
    ax.set_title("tuned gains against the defaults")
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "gains.png"), dpi=110)
    plt.close(fig)


def ranking_plot(labels: list[str], mean: np.ndarray, half_ci: np.ndarray, measure_name: str, path: str) -> None:
    """Horizontal bars of the mean measure with 95 % intervals, best on top (one-team rankings)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 0.45 * len(labels) + 1.2))
    y = np.arange(len(labels))[::-1]
    ax.barh(y, mean, xerr=np.nan_to_num(half_ci), color="#4c78a8", capsize=3)
    ax.set_yticks(y, labels)
    ax.set_xlabel(f"mean {measure_name} (95% CI)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def tournament_heatmap(labels: list[str], score_share: np.ndarray, goal_diff: np.ndarray, path: str) -> None:
    """Heatmap of row-vs-column score share ((W + D/2) / games), annotated with mean goal difference."""
    plt = _pyplot()
    k = len(labels)
    fig, ax = plt.subplots(figsize=(1.2 * k + 3, 1.0 * k + 2))
    im = ax.imshow(score_share, vmin=0.0, vmax=1.0, cmap="RdYlGn")
    for i in range(k):
        for j in range(k):
            if i != j and np.isfinite(score_share[i, j]):
                ax.text(
                    j,
                    i,
                    f"{score_share[i, j]:.0%}\n{goal_diff[i, j]:+.2f}",
                    ha="center",
                    va="center",
                    fontsize=8,
                )
    ax.set_xticks(range(k), labels, rotation=30, ha="right", fontsize=8)
    ax.set_yticks(range(k), labels, fontsize=8)
    ax.set_xlabel("opponent")
    ax.set_ylabel("strategy")
    fig.colorbar(im, ax=ax, label="score share (W + D/2) / games")
    ax.set_title("tournament: row vs column (share, mean goal diff)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def train_plots(history: list[dict[str, Any]], labels: list[str], path: str, solo: bool = False,
                measure_name: str = "score") -> None:
    """Learning curves of ``urwpg train`` (one PNG): the population's fitness (mean, and the band between min
    and max), then per fixed opponent the centre's held-out win rate and goal difference (with its 95 %
    interval); in a one-team mission the held-out measure. Curriculum promotions are marked."""
    if not history:
        return
    plt = _pyplot()
    gens = np.array([h["generation"] for h in history])
    n_panels = 2 if solo else 3
    fig, axes = plt.subplots(n_panels, 1, figsize=(8, 2.6 * n_panels), sharex=True)
    ax = axes[0]
    ax.fill_between(gens, [h["fitness_min"] for h in history], [h["fitness_max"] for h in history], alpha=0.2,
                    label="population min..max")
    ax.plot(gens, [h["fitness_mean"] for h in history], label="population mean")
    ev_g = [h for h in history if h.get("eval")]
    if ev_g:
        ax.plot([h["generation"] for h in ev_g], [h["eval_fitness"] for h in ev_g], "k.-", ms=3,
                label="centre, held-out")
    ax.set_ylabel("fitness")
    ax.legend(fontsize=7, loc="best")
    for h in history:
        if "promoted_to" in h:
            for a in axes:
                a.axvline(h["generation"], color="grey", ls=":", lw=0.8)
    keys = ("goal_diff",) if solo else ("win_rate", "goal_diff")
    names = {"win_rate": "held-out win rate", "goal_diff": f"held-out {measure_name}" if solo else
             "held-out goal diff / match"}
    for ax, key in zip(axes[1:], keys, strict=True):
        for lab in labels:
            pts = [(h["generation"], h["eval"][lab]) for h in ev_g if lab in h["eval"]]
            if not pts:
                continue
            g = np.array([p[0] for p in pts])
            v = np.array([p[1][key] for p in pts])
            ax.plot(g, v, ".-", ms=3, label=lab)
            if key == "goal_diff":
                se = np.array([p[1].get("goal_diff_se", np.nan) for p in pts], np.float64)
                ax.fill_between(g, v - 1.96 * se, v + 1.96 * se, alpha=0.15)
        if key == "goal_diff" and not solo:
            ax.axhline(0, color="grey", lw=0.6)
        if key == "win_rate":
            ax.set_ylim(-0.02, 1.02)
        ax.set_ylabel(names[key])
        ax.legend(fontsize=7, loc="best")
    axes[-1].set_xlabel("generation")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
