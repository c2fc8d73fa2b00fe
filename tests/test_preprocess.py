"""`webeyetrack preprocess` on image folders and videos, including bad input."""

import json

import cv2
import numpy as np
import pytest
import skimage.data

from webeyetrack.cli import main


@pytest.fixture(scope="module")
def astronaut():
    return skimage.data.astronaut()


def _run(*argv) -> int:
    return main(["preprocess", *map(str, argv)])


def _read(path):
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_image_folder_with_bad_files(tmp_path, astronaut, capsys):
    d = tmp_path / "imgs"
    d.mkdir()
    cv2.imwrite(str(d / "face.png"), astronaut[:, :, ::-1])
    cv2.imwrite(str(d / "empty.png"), np.full((240, 320, 3), 90, np.uint8))
    (d / "broken.jpg").write_bytes(b"\xff\xd8 not really a jpeg")
    # two faces side by side (MediaPipe's short-range detector needs them fairly large)
    crop = astronaut[:, 100:400]
    right = np.zeros_like(crop[:, :255])
    right[38 : 38 + 435] = cv2.resize(crop, (255, 435))
    two = np.concatenate([crop, right], axis=1)
    cv2.imwrite(str(d / "two.png"), two[:, :, ::-1])
    out = tmp_path / "out.jsonl"
    assert _run(d, "--out", out, "--patches", tmp_path / "patches", "--focal-px", 700) == 0
    recs = {r["frame"]: r for r in _read(out)}
    assert set(recs) == {"face.png", "empty.png", "broken.jpg", "two.png"}
    f = recs["face.png"]
    assert f["face"] and f["status"] == "ok" and f["eye_state"] == "open"
    assert np.allclose(np.array(f["R"]) @ np.array(f["R"]).T, np.eye(3), atol=1e-4)
    assert 30 < f["face_origin_cm"][2] < 150 and f["face_scale_cm"] == f["face_width_cm"]
    patch = cv2.imread(str(tmp_path / "patches" / f["eye_patch"]))
    assert patch.shape == (128, 512, 3)
    assert recs["empty.png"] == {**recs["empty.png"], "face": False, "status": "no_face"} and "R" not in recs["empty.png"]
    assert recs["broken.jpg"]["status"] == "unreadable" and "R" not in recs["broken.jpg"]
    assert recs["two.png"]["num_faces"] == 2
    # the largest face (the full-size one on the left of the image) is the one measured
    assert recs["two.png"]["face_origin_cm"][0] < 0
    assert "cannot read image broken.jpg" in capsys.readouterr().err


def test_video_has_times_and_keeps_scale(tmp_path, astronaut):
    path = tmp_path / "clip.avi"
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (512, 512))
    for i in range(6):
        frame = astronaut if i != 3 else np.zeros_like(astronaut)
        vw.write(np.ascontiguousarray(np.roll(frame, 2 * i, axis=1)[:, :, ::-1]))
    vw.release()
    out = tmp_path / "v.jsonl"
    assert _run(path, "--out", out) == 0
    recs = _read(out)
    assert [r["frame"] for r in recs] == list(range(6))
    assert [round(r["t_ms"]) for r in recs] == [0, 100, 200, 300, 400, 500]
    assert recs[3]["face"] is False and "R" not in recs[3]
    assert all(r["status"] == "ok" for i, r in enumerate(recs) if i != 3)


def test_bad_inputs_are_clear_errors(tmp_path, capsys):
    assert _run(tmp_path / "missing", "--out", tmp_path / "o.jsonl") == 2
    assert "does not exist" in capsys.readouterr().err
    bad = tmp_path / "clip.mp4"
    bad.write_bytes(b"\x00\x00\x00\x18ftypmp42 truncated")
    assert _run(bad, "--out", tmp_path / "o.jsonl") == 2
    assert "cannot decode video" in capsys.readouterr().err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert _run(empty, "--out", tmp_path / "o.jsonl") == 2
    assert "holds no images" in capsys.readouterr().err


def test_empty_folder_leaves_an_existing_output_alone(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    out = tmp_path / "o.jsonl"
    out.write_text('{"frame": "kept"}\n')
    assert _run(empty, "--out", out) == 2
    assert "holds no images" in capsys.readouterr().err
    assert out.read_text() == '{"frame": "kept"}\n'


def test_one_image_file_is_one_frame(tmp_path, astronaut):
    img = tmp_path / "face.png"
    cv2.imwrite(str(img), astronaut[:, :, ::-1])
    out = tmp_path / "o.jsonl"
    assert _run(img, "--out", out) == 0
    (rec,) = _read(out)
    assert rec["frame"] == "face.png" and rec["t_ms"] is None and rec["status"] == "ok"


def test_unwritable_output_is_a_clear_error(tmp_path, astronaut, capsys):
    d = tmp_path / "imgs"
    d.mkdir()
    cv2.imwrite(str(d / "face.png"), astronaut[:, :, ::-1])
    assert _run(d, "--out", "/proc/x/y.jsonl") == 2
    err = capsys.readouterr().err
    assert "cannot write" in err and "Traceback" not in err


def test_camera_flags_have_one_spelling(tmp_path, astronaut, capsys):
    """--hfov-deg and --focal-px as in `track`; the old --fov-deg still works."""
    img = tmp_path / "face.png"
    cv2.imwrite(str(img), astronaut[:, :, ::-1])
    outs = {}
    for flag in ("--hfov-deg", "--fov-deg"):
        outs[flag] = tmp_path / f"{flag.strip('-')}.jsonl"
        assert _run(img, "--out", outs[flag], flag, 50) == 0
    assert _read(outs["--hfov-deg"]) == _read(outs["--fov-deg"])
    assert _read(outs["--hfov-deg"])[0]["face_origin_cm"] != _read_default(tmp_path, img)[0]["face_origin_cm"]
    with pytest.raises(SystemExit):
        _run(img, "--out", tmp_path / "x.jsonl", "--focal-px", 500, "--hfov-deg", 50)
    capsys.readouterr()
    from webeyetrack.cli import build_parser

    helptext = build_parser()._subparsers._group_actions[0].choices["preprocess"].format_help()
    assert "--hfov-deg" in helptext and "--fov-deg" not in helptext


def _read_default(tmp_path, img):
    out = tmp_path / "default.jsonl"
    assert _run(img, "--out", out) == 0
    return _read(out)


def test_head_pose_method_is_selectable(tmp_path, astronaut):
    d = tmp_path / "imgs"
    d.mkdir()
    cv2.imwrite(str(d / "face.png"), astronaut[:, :, ::-1])
    got = {}
    for method in ("paper", "perspective"):
        out = tmp_path / f"{method}.jsonl"
        assert _run(d, "--out", out, "--focal-px", 700, "--head-pose-method", method) == 0
        got[method] = _read(out)[0]

    # the same landmarks, two estimators: different poses and depths
    assert not np.allclose(got["paper"]["R"], got["perspective"]["R"], atol=1e-4)
    assert got["paper"]["face_origin_cm"][2] != got["perspective"]["face_origin_cm"][2]
    with pytest.raises(SystemExit):
        _run(d, "--out", tmp_path / "x.jsonl", "--head-pose-method", "solvepnp")
