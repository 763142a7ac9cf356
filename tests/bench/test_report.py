"""bench.report: the machine line, Markdown tables and the settings check resumable benchmarks share."""

from __future__ import annotations

from datetime import datetime, timezone

import pytest

from pbd.errors import ABSENT, SettingsChanged
from bench.report import Machine, check_settings, date_utc, machine_line, markdown_table, settings_changes


@pytest.mark.parametrize(
    "machine, expected",
    [
        # every core available: no "of N"
        (Machine("Intel Xeon", 2, 2, "Linux 6.1", "3.11.7", (0.5, 1.25, 2.0)),
         "Intel Xeon, 2 cores, no GPU used; Linux 6.1; Python 3.11.7; load average 0.50 / 1.25 / 2.00"),
        # an affinity mask narrower than the machine
        (Machine("Intel Xeon", 1, 4, "Linux 6.1", "3.11.7", None),
         "Intel Xeon, 1 cores available (of 4), no GPU used; Linux 6.1; Python 3.11.7; load average unknown"),
    ],
)
def test_machine_line(machine, expected):
    assert machine.line() == expected, f"expected {expected!r}"


def test_this_machine_is_described():
    line = machine_line()
    assert " cores" in line and "load average" in line and "Python" in line, f"expected cores, load, Python: {line}"


def test_date_is_utc():
    when = datetime(2026, 12, 12, 9, 12, 30, tzinfo=timezone.utc)
    assert date_utc(when) == "2026-12-12 09:12 UTC"


def test_markdown_table():
    assert markdown_table(["a", "b"], [[1, "x"], ["y", 2.5]]) == ["| a | b |", "|---|---|", "| 1 | x |", "| y | 2.5 |"]
    assert markdown_table(["only"], []) == ["| only |", "|---|"], "expected the header alone for no rows"


@pytest.mark.parametrize(
    "old, new, expected",
    [
        ({"seed": 0}, {"seed": 0}, {}),  # the same: nothing changed
        ({"seed": 0, "noise": True}, {"noise": False, "seed": 0}, {"noise": (True, False)}),  # key order is no change
        ({"rig": {"image_px": [640, 480], "noise": True}}, {"rig": {"image_px": [320, 240], "noise": True}},
         {"rig.image_px": ([640, 480], [320, 240])}),  # nested settings named by a dotted path
        ({"seed": 99}, {"seed": 0, "poses": 4}, {"seed": (99, 0), "poses": (ABSENT, 4)}),  # new setting
        ({"seed": 0, "old": 1}, {"seed": 0}, {"old": (1, ABSENT)}),  # a setting dropped
        ({"level": 1}, {"level": 1.0}, {}),  # JSON's 1 and 1.0 are the same value
    ],
)
def test_settings_changes(old, new, expected):
    assert settings_changes(old, new) == expected, f"expected {expected}"


def test_check_settings_refuses_other_settings_and_says_what_to_do(tmp_path):
    check_settings(tmp_path, None, {"seed": 0})  # no earlier run: fine
    check_settings(tmp_path, {"seed": 0}, {"seed": 0})  # the same settings: resume
    with pytest.raises(SettingsChanged) as refused:
        check_settings(tmp_path, {"seed": 1, "poses": 4}, {"seed": 0, "poses": 4})
    error = refused.value
    assert (error.folder, error.changed) == (str(tmp_path), {"seed": (1, 0)})
    assert str(error) == (f"{tmp_path} holds results made with other settings (seed: 1 there, 0 now); "
                          "use another --out, or delete the folder to start again")
    with pytest.raises(SettingsChanged, match=r"holds labels .*\(poses: absent there, 4 now\); resume elsewhere"):
        check_settings(tmp_path, {}, {"poses": 4}, what="labels", remedy="resume elsewhere")
