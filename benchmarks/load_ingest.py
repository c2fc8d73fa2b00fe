"""Load test of gaze ingestion (loopback only, bounded in time).

Starts the study server in a subprocess on 127.0.0.1 with a fresh data directory, creates a study
and a link, then runs N simulated participants (default 200) that each record 30 Hz gaze and upload
one batch per second for D seconds (default 60) through a retrying upload queue. Afterwards it
checks that every produced sample is stored exactly once and reports the ingest latency
(server-side, from the ``Server-Timing`` header, and client-observed round trip).

    .venv/bin/python benchmarks/load_ingest.py                 # 200 participants x 60 s, SQLite
    .venv/bin/python benchmarks/load_ingest.py -n 20 -d 10     # quick look
    .venv/bin/python benchmarks/load_ingest.py --postgres      # throwaway PostgreSQL cluster
    .venv/bin/python benchmarks/load_ingest.py --postgres --workers 4   # 4 server processes
    DATABASE_URL=postgresql://... .venv/bin/python benchmarks/load_ingest.py

Writes ``result.json`` and ``latency.png`` to ``--out`` (default: a temp dir, printed).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from webeyetrack.server.loadsim import (
    latency_summary,
    prepare_server,
    setup_study,
    simulate,
    verify_exactly_once,
)
from webeyetrack.server.pgtemp import create_database, throwaway_postgres


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-n", "--participants", type=int, default=200)
    ap.add_argument("-d", "--duration", type=float, default=60.0, help="recording seconds per participant")
    ap.add_argument("--rate", type=float, default=30.0, help="gaze samples per second")
    ap.add_argument("--batch-interval", type=float, default=1.0, help="seconds per upload batch")
    ap.add_argument("--workers", type=int, default=1,
                    help="server worker processes (uvicorn --workers); more than 1 needs --postgres or DATABASE_URL")
    ap.add_argument("--postgres", action="store_true",
                    help="run against a throwaway PostgreSQL cluster (initdb/pg_ctl) instead of SQLite")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    if args.participants < 1 or args.duration <= 0 or args.duration > 600:
        ap.error("need >= 1 participant and 0 < duration <= 600 s")
    if args.workers < 1 or (args.workers > 1 and not (args.postgres or os.environ.get("DATABASE_URL"))):
        ap.error("--workers must be >= 1, and more than 1 needs PostgreSQL (--postgres or DATABASE_URL)")
    out = args.out or Path(tempfile.mkdtemp(prefix="wet-load-"))
    out.mkdir(parents=True, exist_ok=True)
    with contextlib.ExitStack() as stack:
        env = {"DATABASE_URL": os.environ["DATABASE_URL"]} if os.environ.get("DATABASE_URL") else {}
        if args.postgres:
            env = {"DATABASE_URL": create_database(stack.enter_context(throwaway_postgres()), "wet_bench")}
        return _run(args, out, env)


def _run(args, out: Path, env: dict) -> int:
    load_at_start = [round(x, 2) for x in os.getloadavg()]
    server, token, url = prepare_server(out / "data", env, args.workers)
    server.start()
    print(f"server {server.url} ({args.workers} worker(s)), database {url.split('@')[-1]}, output {out}",
          file=sys.stderr)
    try:
        link = setup_study(server.url, token, args.participants)

        async def progress(parts):
            from tqdm import tqdm

            total = args.participants * int(args.duration / args.batch_interval)
            with tqdm(total=total, unit="batch", desc="acked batches") as bar:
                while True:
                    await asyncio.sleep(0.5)
                    bar.n = sum(p.acked for p in parts)
                    bar.refresh()

        t0 = time.monotonic()
        parts = asyncio.run(simulate(server.url, link, args.participants, args.duration, args.rate,
                                     args.batch_interval, drain_timeout_s=120, progress=progress))
        wall = time.monotonic() - t0
    finally:
        server.stop()
    check = verify_exactly_once(url, parts)
    server_ms = [v for p in parts for v in p.server_ms[1:]]  # [0] is the session start, not ingest
    client_ms = [v for p in parts for v in p.latencies_ms[1:]]
    result = {
        "participants": args.participants, "duration_s": args.duration, "rate_hz": args.rate,
        "workers": args.workers, "database": "postgresql" if url.startswith("postgresql") else "sqlite",
        "cpus": os.cpu_count(), "load_average_at_start": load_at_start,
        "load_average_at_end": [round(x, 2) for x in os.getloadavg()],
        "batch_interval_s": args.batch_interval, "wall_s": round(wall, 1),
        "batches_acked": sum(p.acked for p in parts), "retries": sum(p.retries for p in parts),
        "ingest_rate_samples_per_s": round(check["stored"] / wall, 1),
        "exactly_once": check, "server_latency": latency_summary(server_ms),
        "client_latency": latency_summary(client_ms),
    }
    (out / "result.json").write_text(json.dumps(result, indent=2))
    _plot(server_ms, client_ms, result, out / "latency.png")
    print(json.dumps(result, indent=2))
    ok = check["stored"] == check["produced"] and not (check["missing"] or check["duplicated"] or check["unexpected"])
    print("EXACTLY ONCE: " + ("yes" if ok else "NO"), file=sys.stderr)
    return 0 if ok else 1


def _plot(server_ms, client_ms, result, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(8, 4))
    hi = max(np.percentile(client_ms, 99.9) if client_ms else 1, 1)
    bins = np.linspace(0, hi, 80)
    ax.hist(server_ms, bins=bins, alpha=0.6, label="server (Server-Timing)")
    ax.hist(client_ms, bins=bins, alpha=0.6, label="client round trip")
    for name, s in (("server", result["server_latency"]), ("client", result["client_latency"])):
        if s:
            ax.axvline(s["p99_ms"], ls="--", color="C0" if name == "server" else "C1", label=f"{name} p99 {s['p99_ms']:.1f} ms")
    ax.set_xlabel("ingest latency per batch (ms)")
    ax.set_ylabel("batches")
    ax.set_yscale("log")
    ax.set_title(f"{result['participants']} participants x {result['duration_s']:.0f} s at {result['rate_hz']:.0f} Hz")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)


if __name__ == "__main__":
    sys.exit(main())
