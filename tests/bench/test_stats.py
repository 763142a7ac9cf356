"""bench.stats against tables whose answers are known by hand, from printed tables and from identities."""

import numpy as np
import pytest
from scipy import stats as scipy_stats

from bench.stats import find_comparison, rm_anova, standard_error, tukey_hsd

# 4 subjects x 3 treatments, small integers so every sum of squares can be checked by hand:
#   treatment sums 8, 16, 28 (means 2, 4, 7); subject sums 12, 18, 12, 10; grand total 52 (N = 12)
#   sum of squares of all values 294, correction term 52^2 / 12 = 225.333
#   SS_total = 294 - 225.333 = 68.667
#   SS_treatment = (8^2 + 16^2 + 28^2) / 4 - 225.333 = 50.667
#   SS_subjects = (12^2 + 18^2 + 12^2 + 10^2) / 3 - 225.333 = 12.0
#   SS_error = 68.667 - 50.667 - 12 = 6.0, df 2 and 6, MS_error = 1.0, F = 25.333
HAND = np.array([
    [2, 4, 6],
    [3, 5, 10],
    [1, 4, 7],
    [2, 3, 5],
], dtype=float)


def test_rm_anova_matches_the_hand_computed_sums_of_squares():
    result = rm_anova(HAND)
    assert result.ss_treatment == pytest.approx(50.0 + 2.0 / 3.0)
    assert result.ss_subjects == pytest.approx(12.0)
    assert result.ss_error == pytest.approx(6.0)
    assert (result.df_treatment, result.df_error) == (2, 6)
    assert result.ms_error == pytest.approx(1.0)
    assert result.f == pytest.approx(76.0 / 3.0)
    assert result.p == pytest.approx(scipy_stats.f.sf(76.0 / 3.0, 2, 6))
    assert result.p < 0.01, "F(2, 6) = 25.3 is beyond the 1% critical value 10.92 of printed F tables"


def test_tukey_hsd_on_the_repeated_measures_error_term():
    comparisons = tukey_hsd(HAND, ["A", "B", "C"])
    # sqrt(MS_error / n) = sqrt(1 / 4) = 0.5; differences 2, 5, 3 -> q = 4, 10, 6
    expected = {("A", "B"): (-2.0, 4.0), ("A", "C"): (-5.0, 10.0), ("B", "C"): (-3.0, 6.0)}
    assert [(c.a, c.b) for c in comparisons] == list(expected)
    for c in comparisons:
        diff, q = expected[(c.a, c.b)]
        assert c.mean_difference == pytest.approx(diff), f"{c.a}-{c.b}"
        assert c.q == pytest.approx(q), f"{c.a}-{c.b}"
        assert c.p == pytest.approx(scipy_stats.studentized_range.sf(q, 3, 6), rel=1e-6), f"{c.a}-{c.b}"
    # printed Tukey tables: q(0.05; k=3, df=6) = 4.34, so A-B (q = 4) is not significant, the others are
    by_pair = {(c.a, c.b): c for c in comparisons}
    assert not by_pair[("A", "B")].significant
    assert by_pair[("A", "C")].significant and by_pair[("B", "C")].significant
    half_width = by_pair[("A", "B")].ci_high - by_pair[("A", "B")].mean_difference
    assert half_width == pytest.approx(4.339 * 0.5, abs=0.002)


def test_two_treatments_reduce_to_the_paired_t_test():
    rng = np.random.default_rng(3)
    table = rng.random((9, 2))
    t = scipy_stats.ttest_rel(table[:, 0], table[:, 1])
    anova = rm_anova(table)
    assert anova.f == pytest.approx(t.statistic**2), "F = t^2 for two treatments"
    assert anova.p == pytest.approx(t.pvalue)
    (comparison,) = tukey_hsd(table, ["x", "y"])
    assert comparison.p == pytest.approx(t.pvalue, rel=1e-5), "Tukey with k = 2 is the paired t test"


def test_no_error_variance():
    # each subject is shifted by a constant: the treatments differ with no error at all
    shifted = np.array([[0.0, 1.0], [0.5, 1.5], [0.2, 1.2]])
    result = rm_anova(shifted)
    assert result.f == float("inf") and result.p == 0.0
    # nothing varies between treatments
    flat = np.array([[0.3, 0.3], [0.6, 0.6]])
    assert rm_anova(flat).p == 1.0
    assert tukey_hsd(flat, ["x", "y"])[0].p == 1.0


def test_find_comparison_turns_the_difference_around():
    comparisons = tukey_hsd(HAND, ["A", "B", "C"])
    c = find_comparison(comparisons, "C", "A")
    assert c.mean_difference == pytest.approx(5.0) and c.ci_low > 0
    assert find_comparison(comparisons, "A", "Z") is None


@pytest.mark.parametrize("bad, message", [
    (np.ones(3), "table"),                    # one dimension only
    (np.ones((1, 3)), "at least 2 subjects"),  # one subject
    (np.array([[1.0, np.nan], [1.0, 2.0]]), "missing"),
])
def test_bad_tables_are_refused(bad, message):
    with pytest.raises(ValueError, match=message):
        rm_anova(bad)


def test_standard_error():
    # values 1..5: sample sd sqrt(2.5), n = 5
    assert standard_error([1, 2, 3, 4, 5]) == pytest.approx(np.sqrt(2.5) / np.sqrt(5))
    assert np.isnan(standard_error([1.0]))
