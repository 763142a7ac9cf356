"""The report of ``pbd bench learn``: the learning curves as a Markdown table and a PNG.

From ``learning.csv`` (:mod:`bench.learn.bench`): for every user, one table row per ranker and set with
top-3 (and top-1) agreement after each number of selections, the retraining times of the learners,
and a figure with one panel per user: top-3 agreement against selections, one line per ranker, solid
on the trained objects' held-out poses, dashed on the novel objects.

Writes ``learning.md`` and ``learning.png``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bench.report import date_utc, machine_line, markdown_table
from pbd.atomic import atomic_write_text

TARGET_TOP3 = 0.8
"""The issue's figure: pairwise top-3 agreement after 8 selections, for every geometric user."""
TARGET_RETRAIN_S = 0.5


def _num(value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return float("nan")


def curves(rows: list[dict]) -> dict[tuple[str, str, str], dict[int, tuple[float, float, int]]]:
    """(user, ranker, set) -> {selections: (top1, top3, looks)}."""
    out: dict = {}
    for row in rows:
        out.setdefault((row["user"], row["ranker"], row["set"]), {})[int(row["selections"])] = (
            _num(row["top1"]), _num(row["top3"]), int(row["looks"]))
    return out


def _cell(value: float) -> str:
    return "-" if value != value else f"{value:.2f}"


def markdown(rows: list[dict], summary, config) -> str:
    data = curves(rows)
    ks = sorted({int(r["selections"]) for r in rows})
    users = [u for u in config.users if any(key[0] == u for key in data)]
    rankers = [r for r in summary.rankers if any(key[1] == r for key in data)]
    lines = ["# pbd bench learn: do the rankers come to prefer what the user prefers?", "",
             f"{date_utc()}; {machine_line()}", "",
             f"Objects: `{config.objects}`; held-out poses per object: {config.test_poses}; seed {config.seed}. "
             "Top-3 agreement (top-1 in brackets): the share of held-out looks where the candidate the user would "
             "choose is among the ranker's first three (is its first).", ""]
    for user in users:
        lines += [f"## user `{user}`", ""]
        header = ["ranker", "set", "looks"] + [f"k={k}" for k in ks]
        body = []
        for ranker in rankers:
            for s in ("trained", "novel"):
                cells = data.get((user, ranker, s), {})
                looks = max((v[2] for v in cells.values()), default=0)
                body.append([ranker, s, looks] + [f"{_cell(cells[k][1])} ({_cell(cells[k][0])})" if k in cells else ""
                                                  for k in ks])
        lines += markdown_table(header, body) + [""]
    times = [(_num(r["retrain_s"]), int(r["selections"]), r["ranker"], _num(r.get("retrain_cpu_s") or "nan"))
             for r in rows if r.get("retrain_s") not in ("", None)]
    if times:
        lines += ["## retraining (store the choice through the hook, then `ChoiceLearning.retrain`)", "",
                  f"Target: under {TARGET_RETRAIN_S} s after one selection. Wall and CPU seconds of the ranker's "
                  "own retrain (the store's write included), at most over the users:", ""]
        body = []
        for ranker in sorted({t[2] for t in times}):
            one = [t for t in times if t[2] == ranker and t[1] == 1]
            worst = max(_num(r["retrain_max_s"]) for r in rows
                        if r["ranker"] == ranker and r.get("retrain_max_s") not in ("", None))
            body.append([ranker, _cell(max(t[0] for t in one)) if one else "-",
                         _cell(max(t[3] for t in one)) if one else "-", _cell(worst)])
        lines += markdown_table(["ranker", "after 1 selection, wall s", "CPU s", "slowest retrain of the run, wall s"],
                                body) + [""]
    target_k = 8 if 8 in ks else max(ks)
    for learner in [r for r in rankers if r in getattr(summary, "learners", ["pairwise"])]:
        misses = []
        for user in users:
            if user == "success":
                continue
            for s in ("trained", "novel"):
                cell = data.get((user, learner, s), {}).get(target_k)
                if cell is not None and not cell[1] >= TARGET_TOP3:
                    misses.append(f"{user}/{s} {cell[1]:.2f}")
        lines += [f"Target: {learner} top-3 at least {TARGET_TOP3} after {target_k} selections for every geometric "
                  "user, trained and novel: " + ("met." if not misses else "missed: " + ", ".join(misses) + "."), ""]
    return "\n".join(lines)


def figure(rows: list[dict], summary, config, path: Path) -> None:
    # lazy: matplotlib takes about 0.5 s to import; only plotting needs it
    import matplotlib

    matplotlib.use("Agg")
    # lazy: matplotlib takes about 0.5 s to import; only plotting needs it
    import matplotlib.pyplot as plt

    data = curves(rows)
    users = [u for u in config.users if any(key[0] == u for key in data)]
    fig, axes = plt.subplots(1, max(1, len(users)), figsize=(3.2 * max(1, len(users)), 3.2), sharey=True, squeeze=False)
    colours = {"pairwise": "tab:blue", "pairwise-geo": "tab:purple", "random": "tab:grey", "pointwise": "tab:green",
               "agile": "tab:orange"}
    for ax, user in zip(axes[0], users):
        for ranker in summary.rankers:
            for s, style in (("trained", "-"), ("novel", "--")):
                cells = data.get((user, ranker, s))
                if not cells:
                    continue
                ks = sorted(cells)
                ax.plot(ks, [cells[k][1] for k in ks], style, marker="o", markersize=3,
                        color=colours.get(ranker), label=f"{ranker} ({s})")
        ax.set_xscale("log", base=2)
        ax.set_title(f"user: {user}")
        ax.set_xlabel("selections")
        ax.set_ylim(0, 1.02)
        ax.axhline(TARGET_TOP3, color="k", linewidth=0.5, linestyle=":")
    axes[0][0].set_ylabel("top-3 agreement")
    axes[0][-1].legend(fontsize=6, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_report(out: Path, rows: list[dict], summary, config) -> None:
    atomic_write_text(Path(out) / "learning.md", markdown(rows, summary, config) + "\n")
    if rows:
        figure(rows, summary, config, Path(out) / "learning.png")
