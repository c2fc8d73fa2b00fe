"""Short fault test: the server process is SIGKILLed mid-stream and restarted; after the clients'
retries every sample is stored exactly once (the full-size run is benchmarks/fault_ingest.py)."""

from __future__ import annotations

from webeyetrack.server.loadsim import run_fault_test


def test_kill_and_restart_loses_and_duplicates_nothing(tmp_path):
    r = run_fault_test(tmp_path, n=8, duration_s=4.0, kill_at_s=1.5, down_s=0.5, log=lambda *_: None)
    assert r["produced"] == 8 * 4 * 30
    assert (r["stored"], r["missing"], r["duplicated"], r["unexpected"], r["bad_sessions"]) == (
        r["produced"], 0, 0, 0, 0), r
    assert r["retries"] > 0, "the kill should have forced retries"
