"""A real server (uvicorn in a subprocess) is SIGKILLed while a recording chunk is being uploaded,
restarted on the same data directory; the client resumes from the stored state, re-sends what is
missing, completes, and the exported video is byte-identical to what was recorded."""

from __future__ import annotations

import hashlib
import io
import json
import threading
import time
import zipfile

import httpx
import numpy as np
from webeyetrack.server.loadsim import prepare_server

CONSENT = "Video of my face may be recorded for this study."


def _sha(b: bytes) -> str:
    return hashlib.sha256(b).hexdigest()


def _put(client, base, h, uid, i, data, retries=100, errors=None):
    """The browser's sender: retry on network errors and 5xx until a 2xx."""
    for _ in range(retries):
        try:
            r = client.put(f"{base}/api/participant/session/recordings/{uid}/chunks/{i}", content=data,
                           headers={**h, "X-Content-Sha256": _sha(data), "Content-Type": "application/octet-stream"})
            if r.status_code < 500:
                return r
        except httpx.TransportError:
            if errors is not None:
                errors.append(i)
        time.sleep(0.1)
    raise AssertionError(f"chunk {i} never acknowledged")


def test_kill_9_mid_chunk_upload_then_resume_gives_a_byte_identical_video(tmp_path):
    server, token, _ = prepare_server(tmp_path / "data")
    server.start()
    rng = np.random.default_rng(16)
    chunks = [rng.integers(0, 256, 300_000 + 7 * i if i < 6 else 2_000_000 + i, dtype=np.uint8).tobytes()
              for i in range(12)]
    original = b"".join(chunks)
    uid = "rec-fault-0001"
    try:
        auth = {"Authorization": f"Bearer {token}"}
        with httpx.Client(timeout=10) as c:
            study = c.post(f"{server.url}/api/studies", json={"name": "fault", "recording": {
                "enabled": True, "consent_text": CONSENT}}, headers=auth).json()
            link = c.post(f"{server.url}/api/studies/{study['id']}/links", json={}, headers=auth).json()[0]["token"]
            s = c.post(f"{server.url}/api/participant/sessions", json={
                "link_token": link, "consent": True, "screen": {"width_px": 1600, "height_px": 900}}).json()
            h = {"Authorization": f"Bearer {s['session_token']}"}
            start = {"uid": uid, "consent": {"text_sha256": _sha(CONSENT.encode()), "accepted": True,
                                             "accepted_at_ms": 10.0},
                     "mime_type": "video/webm;codecs=vp8",
                     "screen": {"width_cm": 34.5, "height_cm": 19.4, "width_px": 1600, "height_px": 900,
                                "camera_offset_cm": [0, -1]}, "device": {"frame_rate": 30}}
            assert c.post(f"{server.url}/api/participant/session/recordings", json=start, headers=h).status_code == 201
            for i in range(3):
                assert _put(c, server.url, h, uid, i, chunks[i]).status_code == 201

            # chunk 3 is in flight: half of its body sent, then the server is SIGKILLed
            killed = []

            def slow_body():
                data = chunks[3]
                yield data[: len(data) // 2]
                time.sleep(0.3)  # the server is now reading this request
                server.kill()
                killed.append(time.monotonic())
                yield data[len(data) // 2:]

            try:
                r = c.put(f"{server.url}/api/participant/session/recordings/{uid}/chunks/3", content=slow_body(),
                          headers={**h, "X-Content-Sha256": _sha(chunks[3])})
                cut = False
            except httpx.TransportError:
                cut = True
            assert killed and cut, "the kill should have cut the chunk's request off"
            assert server.proc.poll() is not None  # really dead

            server.start()  # same data directory
            # the page reloads: POST the same uid again -> the stored state, then GET agrees
            r = c.post(f"{server.url}/api/participant/session/recordings", json=start, headers=h)
            assert r.status_code == 200, r.text
            state = c.get(f"{server.url}/api/participant/session/recordings/{uid}", headers=h).json()
            assert state == r.json()
            assert state["chunks"] == [0, 1, 2] and state["bytes"] == sum(map(len, chunks[:3]))
            # the client did not see chunk 2's ack for sure: it re-sends it (a duplicate) and the rest
            assert _put(c, server.url, h, uid, 2, chunks[2]).json()["duplicate"] is True
            for i in range(3, 6):
                assert _put(c, server.url, h, uid, i, chunks[i]).status_code == 201

            # then two more kills at random moments while 2 MB chunks stream (mid-body, mid-write,
            # between the file's rename and the row's commit, or just after it)
            sending = {i: threading.Event() for i in range(6, 12)}

            def killer():
                for i in (7, 10):
                    sending[i].wait(30)
                    time.sleep(float(rng.uniform(0, 0.03)))
                    server.kill()
                    time.sleep(0.2)
                    server.start()

            k = threading.Thread(target=killer)
            k.start()
            errors: list[int] = []
            codes = []
            for i in range(6, 12):
                sending[i].set()
                codes.append(_put(c, server.url, h, uid, i, chunks[i], errors=errors).status_code)
            k.join()
            assert set(codes) <= {200, 201}  # 200: a retry of a chunk the server had stored before dying
            assert len(errors) >= 2, "each kill should have cut a request off or refused the next one"
            state = c.get(f"{server.url}/api/participant/session/recordings/{uid}", headers=h).json()
            assert state["chunks"] == list(range(12)) and state["bytes"] == sum(map(len, chunks))
            frames = [{"i": i, "media_time_ms": i * 1000 / 30, "task": "grid", "target": [0.0, 0.0]} for i in range(10)]
            r = c.post(f"{server.url}/api/participant/session/recordings/{uid}/complete", json={
                "chunk_count": 12, "sha256": _sha(original), "timeline": {"frames": frames}}, headers=h)
            assert r.status_code == 200 and r.json()["bytes"] == len(original), r.text
            z = zipfile.ZipFile(io.BytesIO(c.get(f"{server.url}/api/studies/{study['id']}/export/dataset",
                                                 headers=auth).content))
            meta = json.loads(z.read("dataset.json"))
            (p,) = meta["participants"]
            assert z.read(f"{p['participant']}/video.webm") == original  # byte-identical
            assert p["sha256"] == _sha(original)
    finally:
        server.stop()
    # no temporary file of the cut-off write is left in the recording's folder
    (d,) = (tmp_path / "data" / "recordings").glob(f"*/*/{uid}")
    assert sorted(x.name for x in d.iterdir()) == sorted(
        [f"{i:06d}-{_sha(chunks[i])}.chunk" for i in range(12)] + ["timeline.json"])
