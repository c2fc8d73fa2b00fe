"""Regression tests: the CLI answers bad input with a one-line error (rc 2), never a traceback or a
silently wrong result (``serve``, ``admin``, ``track``)."""

from __future__ import annotations

import json
import shutil

import cv2
import numpy as np
import pytest

from tests.tracker.conftest import TEST_MODEL
from webeyetrack.cli import build_parser, main


@pytest.fixture
def no_uvicorn(monkeypatch, tmp_path):
    """Record what ``serve`` would start instead of starting it."""
    import uvicorn

    calls = []
    monkeypatch.setattr(uvicorn, "run", lambda *a, **kw: calls.append((a, kw)))
    monkeypatch.setenv("WEBEYETRACK_DATA_DIR", str(tmp_path / "data"))
    monkeypatch.delenv("DATABASE_URL", raising=False)
    return calls


@pytest.mark.parametrize("port", ["70000", "-1", "65536"])
def test_serve_rejects_a_port_out_of_range(no_uvicorn, port, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["serve", "--port", port])
    assert exc.value.code == 2 and "port" in capsys.readouterr().err
    assert no_uvicorn == []


def test_serve_trusts_no_forwarded_headers_itself(no_uvicorn):
    """uvicorn would rewrite the client address from X-Forwarded-For sent from 127.0.0.1; the app
    decides (``trusted_proxies``) instead."""
    assert main(["serve", "--port", "8123"]) == 0
    ((_, kw),) = no_uvicorn
    assert kw["port"] == 8123 and kw["proxy_headers"] is False


@pytest.mark.parametrize("argv", [["serve"], ["admin", "list-researchers"], ["admin", "create-researcher", "x"]])
def test_unusable_data_dir_is_a_clear_error(no_uvicorn, monkeypatch, argv, capsys):
    monkeypatch.setenv("WEBEYETRACK_DATA_DIR", "/proc/x")
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "/proc/x" in err and "Traceback" not in err
    assert no_uvicorn == []


def _video(path, n=6, fps=10.0):
    wr = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (160, 120))
    for _ in range(n):
        wr.write(np.full((120, 160, 3), 100, np.uint8))
    wr.release()
    return path


def test_track_with_corrupt_model_files_is_a_clear_error(tmp_path, capsys):
    model = tmp_path / "model"
    shutil.copytree(TEST_MODEL, model)
    for name in ("encoder.h5", "head.h5"):
        (model / "keras" / name).write_bytes(b"\x89HDF\r\n\x1a\n" + b"\x00" * 100)
    calib = tmp_path / "calib.csv"
    calib.write_text("t_start_ms,t_end_ms,x,y\n0,300,0,0\n")
    rc = main(["track", str(_video(tmp_path / "v.avi")), "--calib", str(calib), "--out", str(tmp_path / "p.csv"),
               "--model", str(model)])
    err = capsys.readouterr().err
    assert rc == 2 and "cannot load" in err and "encoder.h5" in err


def test_track_rejects_negative_calibration_times(tmp_path, capsys):
    calib = tmp_path / "calib.csv"
    calib.write_text("t_start_ms,t_end_ms,x,y\n-500,-100,0,0\n")
    rc = main(["track", str(_video(tmp_path / "v.avi")), "--calib", str(calib), "--out", str(tmp_path / "p.csv"),
               "--model", str(TEST_MODEL)])
    assert rc == 2 and "negative" in capsys.readouterr().err


def test_track_says_when_calibration_windows_are_past_the_video(tmp_path, capsys):
    calib = tmp_path / "calib.csv"
    calib.write_text("t_start_ms,t_end_ms,x,y\n0,300,0,0\n5000,6000,0.2,0.1\n")
    rc = main(["track", str(_video(tmp_path / "v.avi")), "--calib", str(calib), "--out", str(tmp_path / "p.csv"),
               "--model", str(TEST_MODEL)])
    err = capsys.readouterr().err
    assert rc == 2 and "after the video ends" in err and "5000" in err and "face was missing" not in err


def _parsers(parser, path=()):
    """Every (sub-)parser of the CLI with its command path."""
    import argparse

    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _parsers(sub, (*path, name))


def test_camera_flags_are_spelled_alike_in_every_command():
    """One visible spelling per camera flag: --focal-px and --hfov-deg (old spellings are hidden aliases)."""
    seen = {}
    for path, parser in _parsers(build_parser()):
        helptext = parser.format_help()
        for old in ("--fov-deg", "--focal ", "--focal\n", "--focal,"):
            assert old not in helptext, (path, old)
        for a in parser._actions:
            for opt in a.option_strings:
                if "focal" in opt or "fov" in opt:
                    seen.setdefault(opt, []).append(" ".join(path))
    assert {"--focal-px", "--hfov-deg"} <= set(seen), seen
    assert "synth frames" in seen["--focal-px"] and "preprocess" in seen["--hfov-deg"]


def test_synth_frames_focal_flag(tmp_path):
    """`synth frames` spells the focal length --focal-px like the other commands (old --focal kept)."""
    outs = {}
    for flag in ("--focal-px", "--focal"):
        outs[flag] = tmp_path / flag.strip("-")
        assert main(["synth", "frames", "--n", "1", "--seed", "3", "--out", str(outs[flag]), flag, "700"]) == 0
    a = [json.loads(x) for x in (outs["--focal-px"] / "labels.jsonl").read_text().splitlines()]
    b = [json.loads(x) for x in (outs["--focal"] / "labels.jsonl").read_text().splitlines()]
    assert a == b


def test_serve_workers_need_postgresql(no_uvicorn, capsys):
    assert main(["serve", "--workers", "4"]) == 2
    assert "PostgreSQL" in capsys.readouterr().err and no_uvicorn == []


def test_serve_workers_on_postgresql_start_the_factory(no_uvicorn, monkeypatch, pg_url):
    monkeypatch.setenv("DATABASE_URL", pg_url)
    assert main(["serve", "--workers", "4", "--port", "8124"]) == 0
    ((args, kw),) = no_uvicorn
    assert args == ("webeyetrack.server.app:create_app",)
    assert kw["factory"] is True and kw["workers"] == 4 and kw["proxy_headers"] is False


@pytest.fixture
def pg_url(tmp_path):
    from webeyetrack.server.pgtemp import create_database, pg_bindir, throwaway_postgres

    if pg_bindir() is None:
        pytest.skip("PostgreSQL binaries (initdb, pg_ctl) not installed")
    with throwaway_postgres() as base:
        yield create_database(base, "wet_cli")


def test_spoofed_forwarded_for_through_uvicorn_as_serve_configures_it(no_uvicorn, monkeypatch, tmp_path):
    """End to end through uvicorn's app wrapping: with serve's settings, X-Forwarded-For sent from
    127.0.0.1 does not give a client a fresh rate-limit budget (uvicorn's default would)."""
    import uvicorn
    from fastapi.testclient import TestClient

    monkeypatch.setenv("WEBEYETRACK_SESSION_CREATE_BURST", "3")
    monkeypatch.setenv("WEBEYETRACK_SESSION_CREATE_PER_MIN", "0.001")
    assert main(["serve"]) == 0
    ((args, kw),) = no_uvicorn
    app = args[0]
    from webeyetrack.server.cli import create_researcher

    auth = {"Authorization": f"Bearer {create_researcher(app.state.db, 'r')}"}

    def codes(loaded) -> list[int]:
        with TestClient(loaded, client=("127.0.0.1", 5000)) as c:
            study = c.post("/api/studies", json={"name": "s"}, headers=auth).json()
            link = c.post(f"/api/studies/{study['id']}/links", json={"max_sessions": 50}, headers=auth).json()[0]
            return [c.post("/api/participant/sessions", headers={"X-Forwarded-For": f"198.51.100.{i}"}, json={
                "link_token": link["token"], "consent": True, "screen": {"width_px": 800, "height_px": 600}}).status_code
                for i in range(5)]

    def loaded(**config):
        cfg = uvicorn.Config(app, **config)
        cfg.load()
        return cfg.loaded_app

    assert codes(loaded(proxy_headers=True)) == [201] * 5  # uvicorn's default believes 127.0.0.1's header
    app.state.link_limiter = type(app.state.link_limiter)(0.001 / 60, 3)  # a fresh budget
    assert codes(loaded(**{k: v for k, v in kw.items() if k in ("proxy_headers",)})) == [201, 201, 201, 429, 429]
    app.state.db.dispose()


def test_response_map_needs_an_exported_model(tmp_path, capsys):
    """`response-map` on a folder without a model card stops before rendering anything."""
    rc = main(["response-map", "--model", str(tmp_path / "nothing"), "--data", str(tmp_path / "renders"),
               "--out", str(tmp_path / "out")])
    assert rc == 2 and "model_card.json" in capsys.readouterr().err
    assert not (tmp_path / "renders").exists()
