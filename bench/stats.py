"""Statistics for comparing rankers on the same objects: one-way repeated-measures ANOVA, Tukey HSD
post tests on its error term, and standard errors.

The data are a table ``values[subject, treatment]``: in the grasp experiment a subject is an object
and a treatment a ranker, and each cell is that ranker's success rate on that object (the mean over
its poses). Every object is measured under every ranker, so the design is within-subject: the
between-object variation is taken out of the error term, as the paper does.

With n subjects, k treatments, grand mean G, treatment means T_j and subject means S_i:

- SS_treatment = n * sum_j (T_j - G)^2, df k - 1
- SS_subjects = k * sum_i (S_i - G)^2, df n - 1
- SS_error = SS_total - SS_treatment - SS_subjects, df (n - 1)(k - 1)
- F = (SS_treatment / (k - 1)) / (SS_error / ((n - 1)(k - 1))), p from the F distribution.

Tukey HSD on the repeated-measures error term: for treatments a and b,
q = |T_a - T_b| / sqrt(MS_error / n), p = P(Q > q) for the studentized range Q with k groups and the
error's degrees of freedom (``scipy.stats.studentized_range``); the simultaneous confidence interval
of T_a - T_b is +- q_crit * sqrt(MS_error / n). For k = 2 the p value equals the paired t test's.

No sphericity correction is applied (with success rates bounded in [0, 1] the F test is
approximate, as in the paper). Pure numpy and scipy; the core may import this module.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations
from typing import Sequence

import numpy as np


@dataclass(frozen=True)
class AnovaResult:
    """A one-way repeated-measures ANOVA."""

    f: float
    """The F statistic (inf when the error term is 0 and the treatments differ, nan when nothing varies)."""
    p: float
    """P(F' > f) under the null hypothesis of equal treatment means."""
    df_treatment: int
    df_error: int
    ss_treatment: float
    ss_subjects: float
    ss_error: float
    ms_error: float
    """Mean square of the error term, used by :func:`tukey_hsd`."""
    n_subjects: int
    n_treatments: int


@dataclass(frozen=True)
class Comparison:
    """One pair of treatments in a Tukey HSD post test."""

    a: str
    b: str
    mean_difference: float
    """Mean of a minus mean of b."""
    q: float
    """Studentized range statistic |difference| / sqrt(MS_error / n)."""
    p: float
    """Family-wise adjusted p value."""
    ci_low: float
    ci_high: float
    """Simultaneous confidence interval of the difference, at ``1 - alpha``."""

    @property
    def significant(self) -> bool:
        return self.p < 0.05


def _scipy_stats():
    """scipy.stats, imported on first use."""
    # lazy: scipy.stats takes about 0.5 s to import; only the final analysis of an experiment needs it
    from scipy import stats

    return stats


def _table(values) -> np.ndarray:
    table = np.asarray(values, dtype=np.float64)
    if table.ndim != 2:
        raise ValueError(f"expected a (subjects, treatments) table, got shape {table.shape}")
    n, k = table.shape
    if n < 2 or k < 2:
        raise ValueError(f"need at least 2 subjects and 2 treatments, got {n} subjects and {k} treatments")
    if not np.all(np.isfinite(table)):
        raise ValueError("the table has missing (non-finite) values; every subject needs every treatment")
    return table


def standard_error(values: Sequence[float]) -> float:
    """Standard error of the mean: sample standard deviation (ddof 1) over sqrt(n); nan below 2 values."""
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    if len(v) < 2:
        return float("nan")
    return float(np.std(v, ddof=1) / np.sqrt(len(v)))


def rm_anova(values) -> AnovaResult:
    """One-way repeated-measures ANOVA of ``values[subject, treatment]`` (module docstring)."""
    table = _table(values)
    n, k = table.shape
    grand = table.mean()
    ss_total = float(((table - grand) ** 2).sum())
    ss_treatment = float(n * ((table.mean(axis=0) - grand) ** 2).sum())
    ss_subjects = float(k * ((table.mean(axis=1) - grand) ** 2).sum())
    ss_error = max(ss_total - ss_treatment - ss_subjects, 0.0)
    df_t, df_e = k - 1, (n - 1) * (k - 1)
    ms_t, ms_e = ss_treatment / df_t, ss_error / df_e
    scale = max(ss_total, 1.0)
    if ss_error <= 1e-12 * scale:
        ms_e = 0.0
        f, p = (float("inf"), 0.0) if ss_treatment > 1e-12 * scale else (float("nan"), 1.0)
    else:
        f = ms_t / ms_e
        p = float(_scipy_stats().f.sf(f, df_t, df_e))
    return AnovaResult(float(f), p, df_t, df_e, ss_treatment, ss_subjects, ss_error, float(ms_e), n, k)


def tukey_hsd(values, names: Sequence[str], alpha: float = 0.05, anova: AnovaResult | None = None) -> list[Comparison]:
    """Tukey HSD for every pair of treatments (in ``names`` order: (0, 1), (0, 2), ...), on the
    repeated-measures error term of :func:`rm_anova`."""
    table = _table(values)
    n, k = table.shape
    if len(names) != k:
        raise ValueError(f"{len(names)} names for {k} treatments")
    anova = anova or rm_anova(table)
    means = table.mean(axis=0)
    scale = np.sqrt(anova.ms_error / n)
    q_crit = float(_scipy_stats().studentized_range.ppf(1.0 - alpha, k, anova.df_error))
    out = []
    for i, j in combinations(range(k), 2):
        diff = float(means[i] - means[j])
        if scale == 0.0:
            q = float("inf") if abs(diff) > 1e-12 else 0.0
            p = 0.0 if q == float("inf") else 1.0
        else:
            q = abs(diff) / scale
            p = float(_scipy_stats().studentized_range.sf(q, k, anova.df_error))
        half = q_crit * scale
        out.append(Comparison(names[i], names[j], diff, q, min(max(p, 0.0), 1.0), diff - half, diff + half))
    return out


def find_comparison(comparisons: Sequence[Comparison], a: str, b: str) -> Comparison | None:
    """The comparison of ``a`` with ``b`` (either order; the difference is turned to a - b), or None."""
    for c in comparisons:
        if (c.a, c.b) == (a, b):
            return c
        if (c.a, c.b) == (b, a):
            return Comparison(a, b, -c.mean_difference, c.q, c.p, -c.ci_high, -c.ci_low)
    return None
