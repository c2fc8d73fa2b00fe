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


def test_several_workers_on_postgresql_killed_together_lose_and_duplicate_nothing(tmp_path, pg_server):
    """Two uvicorn workers sharing one PostgreSQL database, all SIGKILLed at once and restarted."""
    from webeyetrack.server.pgtemp import create_database

    env = {"DATABASE_URL": create_database(pg_server, "wet_fault")}
    r = run_fault_test(tmp_path, n=8, duration_s=5.0, kill_at_s=2.0, down_s=0.5, log=lambda *_: None, env=env,
                       workers=2)
    assert r["produced"] == 8 * 5 * 30
    assert (r["stored"], r["missing"], r["duplicated"], r["unexpected"], r["bad_sessions"]) == (
        r["produced"], 0, 0, 0, 0), r
    assert r["retries"] > 0, "the kill should have forced retries"


def test_stop_leaves_no_worker_behind(tmp_path, pg_server):
    import httpx
    from webeyetrack.server.loadsim import prepare_server
    from webeyetrack.server.pgtemp import create_database

    server, _, _ = prepare_server(tmp_path, {"DATABASE_URL": create_database(pg_server, "wet_stop")}, workers=2)
    server.start()
    assert httpx.get(server.url + "/api/health").status_code == 200
    assert len(server.running_in_group()) >= 3  # supervisor + 2 workers
    server.stop()
    assert server.running_in_group() == [], "a worker process outlived stop()"
