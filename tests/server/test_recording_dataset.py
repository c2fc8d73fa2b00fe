"""From a recorded session to evaluation: a WebM made with OpenCV (VP8, as MediaRecorder writes) is
uploaded through the recording API with its timeline, exported as a dataset, converted by
`webeyetrack convert-dataset webeyetrack-recordings`, and `webeyetrack eval` runs on it. The
targets recovered frame by frame are the timeline's."""

from __future__ import annotations

import csv
import hashlib
import io
import json
import zipfile

import cv2
import numpy as np
import pytest
from webeyetrack.training.blazegaze.data import ShardDataset
from webeyetrack.training.datasets import webeyetrack_recordings as wr

from tests.blazegaze.toy_shards import make_arrays
from tests.server.conftest import bearer
from tests.server.test_recordings import BASE, put, recording_on, start_body

N_FRAMES = 36
FPS = 30.0
NO_ROW = {5, 17}  # the page logged no row for these frames (decoded, but skipped and counted)
NO_TARGET = {0, 1}  # rows without a dot (before the task started)
TASKS = ["grid", "pursuit", "head"]


def _webm(path, flip: bool) -> bytes:
    import skimage.data

    face = cv2.cvtColor(skimage.data.astronaut(), cv2.COLOR_RGB2BGR)
    if flip:
        face = face[:, ::-1].copy()
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"VP80"), FPS, (face.shape[1], face.shape[0]))
    if not w.isOpened():
        pytest.fail("this OpenCV build cannot write WebM (VP8)")
    for i in range(N_FRAMES):
        w.write(np.roll(face, (i % 4) - 2, axis=1))  # a slightly moving head
    w.release()
    return path.read_bytes()


def _target(i: int) -> list[float]:
    return [round(-0.4 + 0.8 * (i % 7) / 6, 4), round(-0.3 + 0.6 * (i % 5) / 4, 4)]


def _timeline(seed: int) -> dict:
    rng = np.random.default_rng(seed)
    frames = []
    for i in range(N_FRAMES):
        if i in NO_ROW:
            continue
        jitter = float(rng.uniform(-8, 8))  # the page's media times are not the encoder's to the ms
        frames.append({"i": i, "media_time_ms": max(0.0, i * 1000 / FPS + jitter), "task": TASKS[(i // 12) % 3],
                       "target": None if i in NO_TARGET else _target(i), "instruction": None,
                       "prediction": {"state": "ok", "x": 0.0, "y": 0.0}})
    return {"frames": frames, "events": []}


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """Two sessions' recordings uploaded and exported by a real app; the zip's path."""
    from webeyetrack.server.settings import Settings

    from tests.server.conftest import Env

    base = tmp_path_factory.mktemp("recds")
    e = Env(Settings(data_dir=base / "server"))
    try:
        study = e.study(recording=recording_on(e))
        for k in range(2):
            video = _webm(base / f"v{k}.webm", flip=bool(k))
            h = bearer(e.session(e.link(study["id"])["token"]))
            uid = f"rec-eval-000{k}"
            assert e.client.post(BASE, json=start_body(uid), headers=h).status_code == 201
            parts = [video[i:i + 20_000] for i in range(0, len(video), 20_000)]
            for i, p in enumerate(parts):
                assert put(e, h, uid, i, p).status_code == 201
            r = e.client.post(f"{BASE}/{uid}/complete", json={
                "chunk_count": len(parts), "sha256": hashlib.sha256(video).hexdigest(), "timeline": _timeline(k)},
                headers=h)
            assert r.status_code == 200, r.text
        r = e.client.get(f"/api/studies/{study['id']}/export/dataset", headers=e.auth)
        assert r.status_code == 200
        path = base / "dataset.zip"
        path.write_bytes(r.content)
    finally:
        e.client.close()
        e.app.state.db.dispose()
    return path


def test_reader_matches_decoded_frames_to_rows_by_media_time(exported, tmp_path):
    stats = wr.MatchStats()
    samples = list(wr.load(exported, stats))
    meta = json.loads(zipfile.ZipFile(exported).read("dataset.json"))
    names = [p["participant"] for p in meta["participants"]]
    assert len(names) == 2 and sorted({s.subject for s in samples}) == sorted(names)
    want = [i for i in range(N_FRAMES) if i not in NO_ROW | NO_TARGET]
    for name in names:
        mine = [s for s in samples if s.subject == name]
        assert [s.frame_id for s in mine] == want
        assert all(s.video_frame == s.frame_id for s in mine)  # row i is decoded frame i
        for s in mine:
            np.testing.assert_allclose(s.target_norm, _target(s.frame_id))
        got = dict(stats.participants[name])
        # the fixture's media times carry +-8 ms of jitter, so most rows match by time, not by index
        assert 0 <= got.pop("by_index") <= len(want) + len(NO_TARGET)
        assert got == {"decoded": N_FRAMES, "matched": len(want), "no_row": len(NO_ROW),
                       "row_taken": 0, "no_target": len(NO_TARGET), "rows_unmatched": 0}
    # target in the camera frame: screen 34.5 x 19.4 cm, camera 1 cm above the top-centre
    s = samples[0]
    x_cm, y_cm = s.target_norm[0] * 34.5, (s.target_norm[1] + 0.5) * 19.4
    np.testing.assert_allclose(s.target_camera_cm, [-x_cm, y_cm + 1.0, 0.0])
    assert {x.pose_group for x in samples} == {0, 1, 2}
    # the unpacked folder reads the same
    with zipfile.ZipFile(exported) as zf:
        zf.extractall(tmp_path / "unpacked")
    again = list(wr.load(tmp_path / "unpacked"))
    assert [(x.subject, x.frame_id, x.video_frame) for x in again] == [(x.subject, x.frame_id, x.video_frame)
                                                                      for x in samples]


def test_reader_refuses_other_layouts(tmp_path):
    with pytest.raises(FileNotFoundError, match="no dataset.json"):
        list(wr.load(tmp_path))
    (tmp_path / "dataset.json").write_text(json.dumps({"layout": "webeyetrack-recordings", "version": 2}))
    with pytest.raises(ValueError, match="version 2"):
        list(wr.load(tmp_path))


def test_convert_then_eval_on_the_recordings(exported, tmp_path, capsys):
    from webeyetrack.cli import main

    out = tmp_path / "shards"
    assert main(["convert-dataset", "webeyetrack-recordings", str(exported), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"{2 * N_FRAMES} decoded" in printed and f"skipped {2 * len(NO_ROW)} without a row" in printed
    match = json.loads((out / "recordings_match.json").read_text())
    assert match["no_target"] == 2 * len(NO_TARGET)
    ds = ShardDataset([out])
    f = ds.frames
    zf = zipfile.ZipFile(exported)
    n_expected = 0
    for p in json.loads(zf.read("dataset.json"))["participants"]:
        rows = {int(r["i"]): r for r in csv.DictReader(io.StringIO(zf.read(f"{p['participant']}/frames.csv").decode()))}
        sel = f["subject"] == f"webeyetrack-recordings-{p['participant']}"
        n_expected += sum(1 for r in rows.values() if r["target_x"])
        # every row with a dot comes back once (the face is found in every frame of this video)
        assert sorted(f["frame_id"][sel].tolist()) == sorted(i for i, r in rows.items() if r["target_x"])
        for fid, tn, tc in zip(f["frame_id"][sel], f["target_norm"][sel], f["target_cm"][sel], strict=True):
            r = rows[int(fid)]
            np.testing.assert_allclose(tn, [float(r["target_x"]), float(r["target_y"])], atol=1e-6)
            np.testing.assert_allclose(tc, [float(r["target_x_cm"]) + 34.5 / 2, float(r["target_y_cm"]) + 19.4 / 2],
                                       atol=1e-4)  # shards: cm from the top-left
    assert len(f["frame_id"]) == n_expected == 2 * (N_FRAMES - len(NO_ROW) - len(NO_TARGET))
    # eval on the recordings: train a tiny model on toy subjects, hold the two recorded people out
    from webeyetrack.training.blazegaze.data import write_shard_dir

    toy_arrays = make_arrays()  # the toy eye features padded to the real preprocessing's width
    ef = toy_arrays["eye_features"]
    pad = np.zeros((len(ef), f["eye_features"].shape[1] - ef.shape[1]), np.float32)
    toy_arrays["eye_features"] = np.concatenate([ef, pad], axis=1)
    toy = write_shard_dir(tmp_path / "toy", toy_arrays, shard_size=64, generator={"name": "toy"})
    subjects = sorted(set(f["subject"].tolist()))
    from pathlib import Path

    tiny = Path(__file__).resolve().parents[2] / "training" / "configs" / "tiny.yaml"
    sets = ["--set", f"data.dirs=[{toy}, {out}]", "--set", f"out_dir={tmp_path / 'run'}",
            "--set", f"data.holdout_identities=[{', '.join(subjects)}]", "--set", "maml.inner_lr_sweep=[]"]
    assert main(["train", "--config", str(tiny), *sets]) == 0
    assert main(["eval", "--config", str(tiny), *sets]) == 0
    res = json.loads((tmp_path / "run" / "eval" / "results.json").read_text())
    assert sorted(res["subjects"]) == subjects
    for m in ("blazegaze", "webgazer", "geometry_ridge"):
        assert np.isfinite(res["mean"][m]["0"]["cm"]) and res["mean"][m]["0"]["cm"] > 0


def test_rows_with_the_files_frame_index_match_exactly_even_on_equal_timestamps():
    # a busy camera gave frames 2 and 3 the same millisecond: by time alone row 3 would be ambiguous;
    # the page writes each row's index in the file it read back, and the reader trusts it
    times = [0.0, 33.0, 66.0, 66.0, 100.0, 133.0]
    rows = [{"i": str(i), "_t": t} for i, t in enumerate(times) if i != 4]  # frame 4 was never displayed
    stats = wr.MatchStats()
    pairs = wr.match_frames(times, rows, 16.5, stats)
    assert [(k, int(r["i"])) for k, r in pairs] == [(0, 0), (1, 1), (2, 2), (3, 3), (5, 5)]
    assert stats.by_index == 5 and stats.no_row == 1 and stats.rows_unmatched == 0
    # rows without a usable index (another tool's file) fall back to the nearest time
    rows = [{"i": "", "_t": 33.4}, {"i": "99", "_t": 100.2}]
    stats = wr.MatchStats()
    assert [(k, r["_t"]) for k, r in wr.match_frames(times, rows, 16.5, stats)] == [(1, 33.4), (4, 100.2)]
    assert stats.by_index == 0
