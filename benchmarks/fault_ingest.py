"""Fault test of gaze ingestion: the server is killed (SIGKILL) mid-stream and restarted; after
the clients' retries every sample must be stored exactly once. Loopback only, bounded in time.

    .venv/bin/python benchmarks/fault_ingest.py                     # 50 participants x 30 s, kill at 10 s
    .venv/bin/python benchmarks/fault_ingest.py -n 100 -d 40 --kills 4   # several kills
    .venv/bin/python benchmarks/fault_ingest.py --postgres          # throwaway PostgreSQL cluster
    .venv/bin/python benchmarks/fault_ingest.py --postgres --workers 4   # kill all 4 worker processes at once
    DATABASE_URL=postgresql://... .venv/bin/python benchmarks/fault_ingest.py
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import tempfile
from pathlib import Path

from webeyetrack.server.loadsim import run_fault_test
from webeyetrack.server.pgtemp import create_database, throwaway_postgres


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-n", "--participants", type=int, default=50)
    ap.add_argument("-d", "--duration", type=float, default=30.0)
    ap.add_argument("--kill-at", type=float, default=10.0, help="seconds after the start")
    ap.add_argument("--down", type=float, default=3.0, help="seconds the server stays down")
    ap.add_argument("--kills", type=int, default=1, help="how many kill/restart cycles")
    ap.add_argument("--every", type=float, default=6.0, help="seconds from one kill to the next")
    ap.add_argument("--workers", type=int, default=1,
                    help="server worker processes (uvicorn --workers); more than 1 needs --postgres or DATABASE_URL")
    ap.add_argument("--postgres", action="store_true",
                    help="run against a throwaway PostgreSQL cluster (initdb/pg_ctl) instead of SQLite")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    if not (0 < args.kill_at < args.duration <= 600) or args.kills < 1:
        ap.error("need 0 < --kill-at < --duration <= 600 and --kills >= 1")
    if args.kill_at + (args.kills - 1) * args.every >= args.duration:
        ap.error("the last kill must fall inside the recording (--kill-at + (kills-1)*--every < --duration)")
    if args.workers < 1 or (args.workers > 1 and not (args.postgres or os.environ.get("DATABASE_URL"))):
        ap.error("--workers must be >= 1, and more than 1 needs PostgreSQL (--postgres or DATABASE_URL)")
    out = args.out or Path(tempfile.mkdtemp(prefix="wet-fault-"))
    with contextlib.ExitStack() as stack:
        env = {"DATABASE_URL": os.environ["DATABASE_URL"]} if os.environ.get("DATABASE_URL") else {}
        if args.postgres:
            env = {"DATABASE_URL": create_database(stack.enter_context(throwaway_postgres()), "wet_bench")}
        return _run(args, out, env)


def _run(args, out: Path, env: dict) -> int:
    result = run_fault_test(out / "data", args.participants, args.duration, args.kill_at, args.down, env=env,
                            log=lambda m: print(m, file=sys.stderr), kills=args.kills, every_s=args.every,
                            workers=args.workers)
    result["participants"], result["duration_s"], result["workers"] = args.participants, args.duration, args.workers
    result["database"] = "postgresql" if env.get("DATABASE_URL") else "sqlite"
    print(json.dumps(result, indent=2))
    ok = result["stored"] == result["produced"] and not (result["missing"] or result["duplicated"] or result["unexpected"])
    print("EXACTLY ONCE AFTER KILL/RESTART: " + ("yes" if ok else "NO"), file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
