"""The grasp experiment's report: success rates per object set, the statistics, and the figure.

From ``trials.csv`` (:mod:`bench.grasp.bench`): each object's success rate per ranker is the share of
its poses where that ranker's grasp lifted the object. An object set's figure for a ranker is the mean
of its objects' rates, with the standard error over objects (the paper's error bars). Sets: the
*trained* and *novel* objects, and the *difficult* ones: objects where Random's grasps failed at
least half the time (the paper's definition; undefined without the random ranker). For each set with
at least two objects a one-way repeated-measures ANOVA (objects as subjects, rankers as the
treatment) and Tukey HSD post tests on its error term (:mod:`bench.stats`). Only objects with a trial
of every ranker at every pose count; the others are listed as incomplete.

Writes ``results.md``, ``summary.json`` and ``figure.png`` (grouped bars in the style of the paper's
Figure 4, 1-SE error bars, a star over each ranker that differs from pairwise with p < 0.05).
"""

from __future__ import annotations

import json
import platform
from collections import Counter
from pathlib import Path

import numpy as np

from bench.report import date_utc, machine_line, markdown_table
from bench.stats import rm_anova, standard_error, tukey_hsd

DIFFICULT_RANDOM_FAILURE = 0.5
SETS = ("trained", "novel", "difficult")


def per_object_rates(rows: list[dict], objects: list[str], rankers: list[str], poses: int):
    """({object: {ranker: success rate}} for complete objects, [incomplete objects])."""
    seen: dict[tuple[str, str], dict[int, int]] = {}
    for row in rows:
        pose = int(row["pose"])
        if pose < poses:
            seen.setdefault((row["object"], row["ranker"]), {})[pose] = int(row["success"])
    rates, incomplete = {}, []
    for name in objects:
        cells = [seen.get((name, r), {}) for r in rankers]
        if all(len(c) == poses for c in cells):
            rates[name] = {r: float(np.mean(list(c.values()))) for r, c in zip(rankers, cells)}
        else:
            incomplete.append(name)
    return rates, incomplete


def set_members(rates: dict, roles: dict[str, str]) -> dict[str, list[str]]:
    out = {s: [] for s in SETS}
    for name, by_ranker in rates.items():
        out[roles[name]].append(name)
        if "random" in by_ranker and 1.0 - by_ranker["random"] >= DIFFICULT_RANDOM_FAILURE:
            out["difficult"].append(name)
    return out


def analyse(rates: dict, roles: dict[str, str], rankers: list[str]) -> dict:
    """Per set: objects, mean and SE per ranker, and (two or more objects and rankers) ANOVA and Tukey."""
    result = {}
    for set_name, names in set_members(rates, roles).items():
        entry: dict = {"objects": names, "n": len(names)}
        if names:
            table = np.array([[rates[n][r] for r in rankers] for n in names])
            entry["mean"] = {r: float(table[:, j].mean()) for j, r in enumerate(rankers)}
            entry["se"] = {r: standard_error(table[:, j]) for j, r in enumerate(rankers)}
            if len(names) >= 2 and len(rankers) >= 2:
                anova = rm_anova(table)
                entry["anova"] = {"F": anova.f, "df": [anova.df_treatment, anova.df_error], "p": anova.p}
                entry["tukey"] = [c.__dict__ for c in tukey_hsd(table, rankers, anova=anova)]
        result[set_name] = entry
    return result


def discriminative(rows: list[dict], rates: dict, roles: dict[str, str], rankers: list[str], poses: int) -> dict:
    """Per set ('trained', 'novel', 'all'): trials (object, pose) of the complete objects, and how many of
    them are discriminative: not every ranker's grasp ended alike (all succeeded or all failed)."""
    outcomes: dict[tuple[str, int], dict[str, int]] = {}
    for row in rows:
        if row["object"] in rates and row["ranker"] in rankers and int(row["pose"]) < poses:
            outcomes.setdefault((row["object"], int(row["pose"])), {})[row["ranker"]] = int(row["success"])
    out = {s: {"trials": 0, "discriminative": 0} for s in ("trained", "novel", "all")}
    for (name, _), by_ranker in outcomes.items():
        split = len(set(by_ranker.values())) > 1
        for s in (roles[name], "all"):
            out[s]["trials"] += 1
            out[s]["discriminative"] += int(split)
    for entry in out.values():
        entry["share"] = entry["discriminative"] / entry["trials"] if entry["trials"] else float("nan")
    return out


def write_report(out: Path, rows: list[dict], summary, config) -> dict:
    """Write results.md, summary.json and figure.png into ``out``; returns the analysis."""
    rankers = summary.rankers
    roles = {m.name: m.role for m in summary.members}
    rates, incomplete = per_object_rates(rows, [m.name for m in summary.members], rankers, config.poses)
    analysis = analyse(rates, roles, rankers)
    split = discriminative(rows, rates, roles, rankers, config.poses)
    meta = {
        "date_utc": date_utc(),
        "machine": machine_line(),
        "python": platform.python_version(),
        "objects": config.objects, "poses": config.poses, "seed": config.seed, "jobs": config.jobs,
        "executor": config.executor.describe(config.jobs),
        "image_px": list(config.rig.image_px), "segmenter": config.rig.segmenter, "sampler": config.rig.sampler,
        "rankers": rankers, "skipped_rankers": summary.skipped_rankers, "training": summary.training,
        "models": {k: v for k, v in summary.models.items() if v},
        "timings_s": {k: round(v, 1) for k, v in summary.timings_s.items()},
        "trials_run": summary.trials_run, "trials_resumed": summary.trials_skipped, "incomplete": incomplete,
        "discriminative": split,
    }
    (out / "summary.json").write_text(json.dumps({"meta": meta, "sets": analysis, "per_object": rates},
                                                 indent=2, default=_plain) + "\n")
    (out / "results.md").write_text(markdown(analysis, rates, roles, rankers, rows, meta))
    figure(analysis, rankers, out / "figure.png")
    return analysis


def _plain(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(f"not JSON: {type(value)}")


def _pct(mean: float, se: float) -> str:
    return f"{100 * mean:.1f} ± {100 * se:.1f}" if np.isfinite(se) else f"{100 * mean:.1f}"


def _p(p: float) -> str:
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def markdown(analysis: dict, rates: dict, roles: dict, rankers: list[str], rows: list[dict], meta: dict) -> str:
    times = ", ".join(f"{phase.replace('_', ' ')} {s:.0f} s" for phase, s in meta["timings_s"].items())
    lines = [f"# Grasp experiment: {', '.join(rankers)}", "",
             f"- date: {meta['date_utc']}; machine: {meta['machine']}",
             f"- object set `{meta['objects']}`, {meta['poses']} poses per object, seed {meta['seed']}, "
             f"{meta['jobs']} jobs; camera {meta['image_px'][0]}x{meta['image_px'][1]}, segmenter "
             f"`{meta['segmenter']}`, sampler `{meta['sampler']}`",
             f"- time: {times} "
             f"({meta['trials_run']} trials run, {meta['trials_resumed']} resumed from an earlier run)"]
    for name, why in meta["skipped_rankers"].items():
        lines.append(f"- **ranker `{name}` skipped**: {why}")
    for name, info in (meta["training"] or {}).get("rankers", {}).items():
        t = meta["training"]
        acc = info.get("cv_pair_accuracy")
        lines.append(f"- `{name}` trained on {t['selections']} demonstrator selections over {t['objects']} trained "
                     f"objects ({t['rows']} pairwise rows); cross-validated pair accuracy "
                     f"{'not measured' if acc is None else f'{acc:.3f}'}")
    if meta["models"]:
        lines.append("- model files (sha256, first 12 digits): "
                     + ", ".join(f"`{name}` {digest}" for name, digest in meta["models"].items()))
    if meta["incomplete"]:
        lines.append(f"- incomplete, left out of the statistics: {', '.join(meta['incomplete'])}")
    lines += ["", "## Success rate (%, mean over objects ± 1 standard error)", ""]
    lines += markdown_table(
        ["set", "objects", *rankers],
        ([set_name, entry["n"]] + ([_pct(entry["mean"][r], entry["se"][r]) for r in rankers] if entry["n"]
                                   else ["-"] * len(rankers)) for set_name, entry in analysis.items()))
    split = meta.get("discriminative")
    if split:
        lines += ["", "## Discriminative trials (not every ranker's grasp ended alike)", ""]
        lines += markdown_table(["set", "trials", "discriminative", "share"],
                                ([s, e["trials"], e["discriminative"], f"{100 * e['share']:.0f}%" if e["trials"] else "-"]
                                 for s, e in split.items()))
    lines += ["", "## Statistics (one-way repeated-measures ANOVA, Tukey HSD)", ""]
    for set_name, entry in analysis.items():
        if "anova" not in entry:
            lines.append(f"- {set_name}: not enough objects or rankers for the ANOVA")
            continue
        a = entry["anova"]
        lines += [f"**{set_name}** ({entry['n']} objects): F({a['df'][0]}, {a['df'][1]}) = {a['F']:.2f}, "
                  f"p = {_p(a['p'])}", ""]
        lines += markdown_table(
            ["comparison", "difference (points)", "95% CI", "p"],
            ([f"{c['a']} − {c['b']}", f"{100 * c['mean_difference']:+.1f}",
              f"[{100 * c['ci_low']:+.1f}, {100 * c['ci_high']:+.1f}]", _p(c["p"])] for c in entry["tukey"]))
        lines.append("")
    lines += ["## Difficult objects (Random fails at least half the time)", ""]
    difficult = analysis["difficult"]["objects"]
    lines.append(", ".join(f"{n} ({roles[n]}, Random {100 * rates[n]['random']:.0f}%)" for n in difficult)
                 if difficult else "none" if "random" in rankers else "undefined: the random ranker was not run")
    lines += ["", "## Per object (success rate %)", ""]
    lines += markdown_table(["object", "role", *rankers],
                            ([name, roles[name]] + [f"{100 * rates[name][r]:.0f}" for r in rankers]
                             for name in sorted(rates, key=lambda n: (roles[n], n))))
    stages = Counter((r["ranker"], r["stage"]) for r in rows if r["object"] in rates and r["ranker"] in rankers
                     and int(r["pose"]) < meta["poses"])
    names = sorted({s for _, s in stages})
    lines += ["", "## Outcome stages (trials)", ""]
    lines += markdown_table(["ranker", *names], ([r] + [stages.get((r, s), 0) for s in names] for r in rankers))
    return "\n".join(lines) + "\n"


def figure(analysis: dict, rankers: list[str], path: Path) -> None:
    """Grouped bars, one group per object set, one bar per ranker, 1-SE error bars."""
    # lazy: matplotlib takes about 0.5 s to import; only plotting needs it
    import matplotlib

    matplotlib.use("Agg")
    # lazy: matplotlib takes about 0.5 s to import; only plotting needs it
    import matplotlib.pyplot as plt

    sets = [s for s in SETS if analysis[s]["n"]]
    fig, ax = plt.subplots(figsize=(7.5, 4.2), dpi=120)
    width = 0.8 / len(rankers)
    colours = plt.get_cmap("tab10")
    for j, ranker in enumerate(rankers):
        x = np.arange(len(sets)) + (j - (len(rankers) - 1) / 2) * width
        means = [100 * analysis[s]["mean"][ranker] for s in sets]
        ses = [100 * np.nan_to_num(analysis[s]["se"][ranker]) for s in sets]
        ax.bar(x, means, width * 0.92, yerr=ses, capsize=3, label=ranker, color=colours(j), edgecolor="black",
               linewidth=0.5)
        for xi, s, m, e in zip(x, sets, means, ses):
            if ranker != "pairwise" and "tukey" in analysis[s]:
                c = next((t for t in analysis[s]["tukey"] if {t["a"], t["b"]} == {"pairwise", ranker}), None)
                if c is not None and c["p"] < 0.05:
                    ax.text(xi, min(m + e + 2, 103), "*", ha="center", va="bottom", fontsize=13)
    ax.set_xticks(np.arange(len(sets)))
    ax.set_xticklabels([f"{s}\n({analysis[s]['n']} objects)" for s in sets])
    ax.set_ylabel("grasp success rate (%)")
    ax.set_ylim(0, 110)
    ax.set_yticks(range(0, 101, 20))
    ax.legend(ncol=len(rankers), loc="upper center", bbox_to_anchor=(0.5, 1.13), frameon=False)
    ax.spines[["top", "right"]].set_visible(False)
    ax.text(1.0, -0.2, "error bars: 1 standard error over objects; *: differs from pairwise, Tukey p < 0.05",
            transform=ax.transAxes, ha="right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
