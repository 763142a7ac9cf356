"""The report of ``pbd bench replay`` (:mod:`bench.replay.bench`): success rates with Wilson intervals,
per strategy and perturbation level, as ``results.md``, ``summary.json`` and ``success.png``.

A rate k/n gets the 95% Wilson score interval

    (p + z^2/2n -+ z * sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n),  z = 1.96,

which stays inside [0, 1] and is sensible at 0/n and n/n, where the normal approximation is not.
Both strategies replay the very same scenes, so besides the intervals the report gives the exact
McNemar test on the paired outcomes (two-sided binomial test on the trials where exactly one
strategy succeeded).
"""

from __future__ import annotations

import json
import math
import statistics
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from bench.report import date_utc, machine_line, markdown_table
from pbd.atomic import atomic_write_text

Z_95 = 1.959964


def wilson(k: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval of the proportion k/n (0 <= k <= n); (0, 1) when n is 0."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    centre = p + z * z / (2 * n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    scale = 1 + z * z / n
    return max(0.0, (centre - half) / scale), min(1.0, (centre + half) / scale)


def mcnemar_p(b: int, c: int) -> float:
    """Exact two-sided McNemar p value for b and c discordant pairs (1.0 when there are none)."""
    n = b + c
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(b, c) + 1)) / 2 ** n
    return min(1.0, 2 * tail)


@dataclass(frozen=True)
class Rate:
    """Successes among trials, with the 95% Wilson interval."""

    k: int
    n: int

    @property
    def rate(self) -> float:
        return self.k / self.n if self.n else math.nan

    @property
    def interval(self) -> tuple[float, float]:
        return wilson(self.k, self.n)

    def cell(self) -> str:
        if not self.n:
            return "-"
        lo, hi = self.interval
        return f"{self.k}/{self.n} = {100 * self.rate:.0f}% [{100 * lo:.0f}, {100 * hi:.0f}]"

    def to_json(self) -> dict:
        lo, hi = self.interval
        return {"successes": self.k, "trials": self.n, "rate": None if not self.n else round(self.rate, 4),
                "ci95": [round(lo, 4), round(hi, 4)]}


def rate(rows: list[dict]) -> Rate:
    return Rate(sum(int(r["success"]) for r in rows), len(rows))


def is_perturbed(level) -> bool:
    return bool(level.displacement_m or level.turn_deg or level.distractors or level.touching)


def level_label(level, newline: str = ", ") -> str:
    """'4 cm, 25°' and the distractors, for tables and axes."""
    parts = [f"{100 * level.displacement_m:g} cm, {level.turn_deg:g}°"]
    extras = []
    if level.distractors:
        extras.append(f"{level.distractors} apart")
    if level.touching:
        extras.append(f"{level.touching} touching")
    if extras:
        parts.append(" + ".join(extras))
    return newline.join(parts)


def separated(a: Rate, b: Rate) -> bool:
    """Whether a's interval lies wholly above b's."""
    return bool(a.n and b.n and a.interval[0] > b.interval[1])


def _select(rows, **where) -> list[dict]:
    return [r for r in rows if all(r[k] == v for k, v in where.items())]


def summarise(config, rows: list[dict]) -> dict:
    """Rates per program (and 'all'), level and strategy; pooled perturbed rates; the paired test."""
    programs = sorted({r["program"] for r in rows})
    out: dict = {"levels": {}, "programs": {}, "perturbed": {}, "paired": {}}
    perturbed_names = [lv.name for lv in config.levels if is_perturbed(lv)]
    for level in config.levels:
        out["levels"][level.name] = {"label": level_label(level), **level.model_dump()}
    for program in programs + ["all"]:
        mine = rows if program == "all" else _select(rows, program=program)
        table = {}
        for level in config.levels:
            table[level.name] = {s: rate(_select(mine, level=level.name, strategy=s)).to_json()
                                 for s in config.strategies}
        out["programs"][program] = table
        pooled = [r for r in mine if r["level"] in perturbed_names]
        out["perturbed"][program] = {s: rate(_select(pooled, strategy=s)).to_json() for s in config.strategies}
    if set(config.strategies) >= {"ranked", "demonstrated"}:
        pooled = [r for r in rows if r["level"] in perturbed_names]
        by_key: dict[tuple, dict[str, int]] = {}
        for r in pooled:
            by_key.setdefault((r["program"], r["level"], r["trial"]), {})[r["strategy"]] = int(r["success"])
        pairs = [v for v in by_key.values() if len(v) == 2]
        b = sum(1 for v in pairs if v["ranked"] and not v["demonstrated"])
        c = sum(1 for v in pairs if v["demonstrated"] and not v["ranked"])
        ranked = rate(_select(pooled, strategy="ranked"))
        demonstrated = rate(_select(pooled, strategy="demonstrated"))
        out["paired"] = {"pairs": len(pairs), "ranked_only": b, "demonstrated_only": c, "mcnemar_p": mcnemar_p(b, c),
                         "intervals_separated": separated(ranked, demonstrated)}
    return out


def _failures(rows: list[dict], strategies) -> list[str]:
    counts = {s: Counter(r["stage"] or "?" for r in rows if r["strategy"] == s and not int(r["success"]))
              for s in strategies}
    return markdown_table(["strategy", "why it failed", "trials"],
                          ([s, stage, n] for s in strategies for stage, n in counts[s].most_common()))


def _frame_errors(config, rows: list[dict]) -> list[str]:
    """Per program and level: the frame-estimate error at the demonstrated grasp point, and in the turn.
    Both strategies see the same scene and cloud, so the first strategy's rows stand for both."""
    lines = markdown_table(["program", "level", "trials", "median error at the grasp point (cm)",
                            "90th percentile (cm)", "median turn error (°)", "turn off by more than 90°"], [])
    for program in sorted({r["program"] for r in rows}):
        for level in config.levels:
            mine = _select(rows, program=program, level=level.name, strategy=config.strategies[0])
            metres = sorted(float(r["frame_error_m"]) for r in mine if r["frame_error_m"] not in ("", "nan"))
            degrees = [abs(float(r["frame_error_deg"])) for r in mine if r["frame_error_deg"] not in ("", "nan")]
            if not metres:
                continue
            p90 = metres[min(len(metres) - 1, int(math.ceil(0.9 * len(metres))) - 1)]
            lines.append(f"| {program} | {level.name} | {len(metres)} | {100 * statistics.median(metres):.1f} | "
                         f"{100 * p90:.1f} | {statistics.median(degrees):.0f} | {sum(d > 90 for d in degrees)} |")
    return lines


def markdown(config, rows: list[dict], summary: dict, meta: dict) -> str:
    walls = [float(r["wall_s"]) for r in rows if r.get("wall_s") not in (None, "")]
    lines = [
        "# pbd bench replay",
        "",
        f"- date: {meta['date_utc']}; machine: {meta['machine']}; this invocation {meta['elapsed_s']:.0f} s "
        f"({meta['trials_run']} trials run, {meta['trials_resumed']} resumed); "
        f"{len(walls)} trials took {sum(walls):.0f} s of worker time, median {statistics.median(walls) if walls else 0:.1f} s",
        f"- camera depth noise: {'on' if config.noise else 'off'}; segmenter: {config.segmenter or 'the program’s'}; "
        f"ranker: {config.ranker or 'the program’s'}; {config.trials} scenes per program and level; seed {config.seed}",
        "- success: the whole program ran (the place included); brackets: 95% Wilson intervals",
        "",
    ]
    for program, table in summary["programs"].items():
        pooled = summary["perturbed"][program]
        cells = [Rate(pooled[s]["successes"], pooled[s]["trials"]).cell() for s in config.strategies]
        lines += [f"## {'All programs' if program == 'all' else program}", ""]
        lines += markdown_table(
            ["level", "move, turn, distractors", *config.strategies],
            [[level.name, level_label(level)] + [Rate(table[level.name][s]["successes"],
                                                      table[level.name][s]["trials"]).cell() for s in config.strategies]
             for level in config.levels]
            + [["**perturbed**", "every level but the unperturbed"] + [f"**{c}**" for c in cells]])
        lines.append("")
    paired = summary.get("paired")
    if paired:
        verdict = "do not overlap" if paired["intervals_separated"] else "overlap"
        lines += [
            "## Ranked against demonstrated on the same perturbed scenes", "",
            f"{paired['pairs']} paired scenes: ranked alone succeeded on {paired['ranked_only']}, demonstrated alone "
            f"on {paired['demonstrated_only']} (exact McNemar p = {paired['mcnemar_p']:.2g}); the pooled 95% "
            f"intervals {verdict}.", ""]
    lines += ["## Why replays failed", ""] + _failures(rows, config.strategies) + [""]
    lines += ["## The object frame re-estimated on replay", "",
              "How far the frame estimated at replay (PCA box of the segment) is off the object's true motion since "
              "the demonstration: the distance between where it carries the demonstrated grasp point and where the "
              "object took that point, and the error in the turn (the `demonstrated` strategy inherits both).", ""]
    lines += _frame_errors(config, rows) + [""]
    return "\n".join(lines)


def plot(config, summary: dict, path: Path) -> None:
    """Success against perturbation size, one panel per program and one for all, Wilson intervals as bars."""
    # lazy: matplotlib takes about 0.5 s to import; only plotting needs it
    import matplotlib

    matplotlib.use("Agg")
    # lazy: matplotlib takes about 0.5 s to import; only plotting needs it
    import matplotlib.pyplot as plt

    programs = list(summary["programs"])
    fig, axes = plt.subplots(1, len(programs), figsize=(4.6 * len(programs), 4.2), sharey=True, squeeze=False)
    colours = {"ranked": "#1f77b4", "demonstrated": "#d62728"}
    x = list(range(len(config.levels)))
    for ax, program in zip(axes[0], programs):
        table = summary["programs"][program]
        for j, strategy in enumerate(config.strategies):
            shift = (j - (len(config.strategies) - 1) / 2) * 0.08
            ys, lows, highs = [], [], []
            for level in config.levels:
                cell = table[level.name][strategy]
                ys.append(math.nan if cell["rate"] is None else cell["rate"])
                lows.append(0.0 if cell["rate"] is None else cell["rate"] - cell["ci95"][0])
                highs.append(0.0 if cell["rate"] is None else cell["ci95"][1] - cell["rate"])
            ax.errorbar([v + shift for v in x], ys, yerr=[lows, highs], marker="o", capsize=3, label=strategy,
                        color=colours.get(strategy))
        ax.set_xticks(x, [level_label(lv, "\n") for lv in config.levels], fontsize=7)
        ax.set_ylim(-0.02, 1.02)
        ax.set_title("all programs" if program == "all" else program, fontsize=10)
        ax.grid(alpha=0.3)
        ax.set_xlabel("perturbation (move, turn, distractors)", fontsize=8)
    axes[0][0].set_ylabel("task success (95% Wilson interval)")
    axes[0][-1].legend(loc="lower left", fontsize=8)
    noise = "camera noise on" if config.noise else "camera noise off"
    fig.suptitle(f"Replay on perturbed scenes: ranked vs demonstrated ({noise}, {config.trials} scenes per point)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write(config, rows: list[dict], out: Path, elapsed_s: float, summary) -> None:
    """``results.md``, ``summary.json`` and ``success.png`` in ``out`` from the trial rows."""
    meta = {
        "date_utc": date_utc(),
        "machine": machine_line(),
        "elapsed_s": elapsed_s, "trials_run": summary.trials_run, "trials_resumed": summary.trials_resumed,
    }
    table = summarise(config, rows)
    atomic_write_text(out / "summary.json", json.dumps({"meta": meta, **table}, indent=2) + "\n")
    atomic_write_text(out / "results.md", markdown(config, rows, table, meta))
    if rows:
        plot(config, table, out / "success.png")
