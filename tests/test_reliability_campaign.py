"""The fault campaign behind the table in docs/validation.md ("Reliability"), run by hand:

    python -m pytest -m slow -s tests/test_reliability_campaign.py

Ten runs per signal (SIGINT, SIGTERM, SIGKILL), each signalled at a random moment (seeded) 0.3-4 s
after the process starts: interpreter start-up, imports, set-up and compile (a cold numba cache
for every third run), and the run itself. For each: exit status, no traceback, the file readable
(or absent, if the signal came before the writer started), its status, and the frames lost: the
frames the run reported as written on stderr ("frame k" lines) that the file does not hold.
"""

from __future__ import annotations

import os
import random
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import impactdem

ROOT = Path(__file__).resolve().parents[1]
ELASTIC = str(ROOT / "examples" / "elastic_impact.toml")
EXPECT = {signal.SIGINT: (130, "interrupted"), signal.SIGTERM: (143, "terminated"),
          signal.SIGKILL: (-9, "killed")}


@pytest.mark.slow
@pytest.mark.parametrize("sig", list(EXPECT), ids=lambda s: s.name)
def test_fault_campaign(tmp_path, sig):
    code, status = EXPECT[sig]
    rng = random.Random(f"campaign-{sig.name}")
    rows = []
    for k in range(10):
        delay = rng.uniform(0.3, 4.0)
        out = tmp_path / f"run{k}.nc"
        env = dict(os.environ)
        if k % 3 == 0:
            env["NUMBA_CACHE_DIR"] = str(tmp_path / f"cold{k}")
        proc = subprocess.Popen(
            [sys.executable, "-m", "impactdem", "run", ELASTIC, "-o", str(out),
             "--set", "time.end=1e-2", "--set", "output.interval=1e-5"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        time.sleep(delay)
        proc.send_signal(sig)
        _, stderr = proc.communicate(timeout=120)
        reported = [int(m) for m in re.findall(r"^frame (\d+) ", stderr, re.M)]
        reported_frames = reported[-1] + 1 if reported else 0
        if out.exists():
            ds = impactdem.open_run(out)
            held, st = ds.sizes["time"], ds.attrs["status"]
        else:
            held, st = 0, "(no file)"
        rows.append((delay, proc.returncode, st, reported_frames, held,
                     "Traceback" in stderr))
        assert proc.returncode == code, stderr
        assert "Traceback" not in stderr, stderr
        assert st.startswith(status) or st == "(no file)"
        assert held >= reported_frames  # no frame the run reported is lost
    print(f"\n{sig.name}: delay [s], exit, status, frames reported, frames in file")
    for r in rows:
        print(f"  {r[0]:.2f}  {r[1]}  {r[2]}  {r[3]}  {r[4]}")
