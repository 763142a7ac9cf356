"""End to end: ``pbd run`` of the bundled program, stopped with SIGTERM once its first step has printed,
exits 143 and leaves a complete record that says the robot was made safe."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PROGRAM = ROOT / "programs" / "pick-and-place.yaml"

pytestmark = [pytest.mark.sim, pytest.mark.slow]


def test_sigterm_during_pbd_run_exits_143_with_a_complete_record(tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])),
               PYTHONUNBUFFERED="1", PBD_WORKSPACE=str(tmp_path / "workspace"))
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "pbd.cli", "run", str(PROGRAM), "--out", str(out)], cwd=tmp_path,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    try:
        for line in proc.stdout:
            lines.append(line)
            if "✓" in line:
                proc.send_signal(signal.SIGTERM)
                break
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert any("✓" in line for line in lines), f"expected the first step to finish before the signal: {lines}"
    assert proc.returncode == 143, f"expected exit 143 after SIGTERM, got {proc.returncode}; stderr:\n{stderr}"
    records = list(out.rglob("record.json"))
    assert len(records) == 1, f"expected one record.json under --out, found {records}"
    record = json.loads(records[0].read_text())
    assert record["success"] is False, f"expected the stopped run recorded as failed, got {record['success']!r}"
    statuses = [(s["id"], s.get("status")) for s in record["steps"]]
    assert all(status in ("ok", "failed") for _, status in statuses), f"expected no step left running: {statuses}"
    assert any("robot made safe" in w for w in record["warnings"]), \
        f"expected 'robot made safe' in the record's warnings, got {record['warnings']}"
