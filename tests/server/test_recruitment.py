"""Recruitment panels: the study's URL parameters are recorded with each session (nothing else of
the URL), the completion/abort redirect is filled in for the participant, and both are exported."""

from __future__ import annotations

import io
import zipfile

import pandas as pd

from tests.server.conftest import bearer

REC = {"url_params": ["PROLIFIC_PID", "STUDY_ID", "SESSION_ID"],
       "completion_url": "https://app.prolific.com/submissions/complete?cc=C1ABC&pid={PROLIFIC_PID}",
       "abort_url": "https://app.prolific.com/submissions/complete?cc=NOCODE"}


def start(env, link: str, params: dict) -> dict:
    r = env.client.post("/api/participant/sessions", json={
        "link_token": link, "consent": True, "screen": {"width_px": 1600, "height_px": 900}, "url_params": params})
    assert r.status_code == 201, r.text
    return r.json()


def test_settings_are_checked(env):
    assert env.study()["recruitment"]["url_params"][:3] == ["PROLIFIC_PID", "STUDY_ID", "SESSION_ID"]  # defaults
    for bad in ({"completion_url": "javascript:alert(1)"}, {"url_params": ["x y"]},
                {"url_params": ["workerId"], "completion_url": "https://x.org/?w={PROLIFIC_PID}"}):
        r = env.client.post("/api/studies", json={"name": "s", "recruitment": bad}, headers=env.auth)
        assert r.status_code == 422, bad
    study = env.study()
    r = env.client.patch(f"/api/studies/{study['id']}", json={"recruitment": REC}, headers=env.auth)
    assert r.status_code == 200 and r.json()["recruitment"] == REC


def test_panel_ids_recorded_redirects_filled_and_exported(env):
    study = env.study(recruitment=REC)
    link = env.link(study["id"], max_sessions=5)["token"]
    pub = env.client.post("/api/participant/study", json={"link_token": link}).json()
    assert pub["url_params"] == REC["url_params"]
    a = start(env, link, {"PROLIFIC_PID": "5f&x=1", "STUDY_ID": "st", "SESSION_ID": "se1", "email": "a@b.org"})
    assert a["completion_url"] == "https://app.prolific.com/submissions/complete?cc=C1ABC&pid=5f%26x%3D1"
    assert a["abort_url"] == REC["abort_url"]
    b = start(env, link, {"PROLIFIC_PID": "p2"})
    for tok, status in ((a["session_token"], "completed"), (b["session_token"], "aborted")):
        r = env.client.post("/api/participant/session/finish", json={"status": status}, headers=bearer(tok))
        assert r.status_code == 204
    sessions = env.client.get(f"/api/studies/{study['id']}/sessions", headers=env.auth).json()
    assert [s["url_params"] for s in sessions] == [{"PROLIFIC_PID": "5f&x=1", "STUDY_ID": "st", "SESSION_ID": "se1"},
                                                  {"PROLIFIC_PID": "p2"}]  # the e-mail was not kept
    csv = pd.read_csv(io.BytesIO(env.client.get(f"/api/studies/{study['id']}/export/csv?table=sessions",
                                                headers=env.auth).content))
    assert csv["PROLIFIC_PID"].tolist() == ["5f&x=1", "p2"] and "email" not in csv.columns
    assert csv["redirect_url"].tolist() == [a["completion_url"], REC["abort_url"]]
    pq = pd.read_parquet(io.BytesIO(env.client.get(f"/api/studies/{study['id']}/export/parquet?table=sessions",
                                                   headers=env.auth).content))
    assert pq["SESSION_ID"].tolist()[0] == "se1"
    # BIDS: participants.tsv carries them for sessions with samples
    sample = {"seq": 0, "samples": [{"t_ms": 0.0, "x": 0.0, "y": 0.0}]}
    env.client.post("/api/participant/session/batches", json=sample, headers=bearer(start(env, link, {
        "PROLIFIC_PID": "p3"})["session_token"]))
    z = zipfile.ZipFile(io.BytesIO(env.client.get(f"/api/studies/{study['id']}/export/bids", headers=env.auth).content))
    part = pd.read_csv(z.open("participants.tsv"), sep="\t")
    assert part["PROLIFIC_PID"].tolist() == ["p3"]
    assert "PROLIFIC_PID" in z.read("README.md").decode()
