"""`webeyetrack synth dataset`: shards in the contract's format, through the inference geometry."""

from __future__ import annotations

import json

import numpy as np
from webeyetrack.training.synth.dataset import FIELDS, FORMAT, write_dataset

from webeyetrack.geometry.screen import Screen


def test_dataset_shards_follow_the_contract(tmp_path):
    man = write_dataset(tmp_path, n=4, seed=2, workers=1, n_subjects=2, shard_size=2, poses_per_group=2,
                        progress=False)
    assert json.loads((tmp_path / "manifest.json").read_text()) == json.loads(json.dumps(man))
    assert man["format"] == FORMAT and man["patch_shape"] == [128, 512, 3]
    assert man["attempted"] == 4 and len(man["shards"]) == 2
    assert man["num_samples"] + sum(man["skipped"].values()) == 4
    assert man["num_samples"] >= 3  # renders are detected (see `synth check`)
    total = 0
    for sh in man["shards"]:
        z = np.load(tmp_path / sh["file"])
        assert set(z.files) == set(FIELDS)
        n = sh["num_samples"]
        total += n
        assert z["patch"].shape == (n, 128, 512, 3) and z["patch"].dtype == np.uint8
        for k in ("head_R", "true_head_R"):
            assert z[k].shape == (n, 3, 3) and z[k].dtype == np.float32
        assert z["subject"].dtype.str.endswith("U32") and z["pose_group"].dtype == np.int32
        assert z["eye_features"].shape[0] == n
        # One pose group per shard here (2 frames each); the estimate is close to the truth.
        assert len(set(z["pose_group"].tolist())) == 1
        for R, Rt in zip(z["head_R"], z["true_head_R"], strict=True):
            ang = np.degrees(np.arccos(np.clip((np.trace(R.T @ Rt) - 1) / 2, -1, 1)))
            assert ang < 25
        assert np.all(np.abs(z["target_norm"]) <= 0.5)
        # the frame looked at a point of its own screen; the label is that point on the label screen
        ls = Screen(**man["generator"]["label_screen"])
        np.testing.assert_allclose(z["target_cm"], ls.norm_to_cm(z["target_norm"]), atol=1e-3)
        assert z["screen"].shape == (n, 3) and np.all(z["screen"][:, 0] < ls.width_cm)
        for tn, sc in zip(z["target_norm"], z["screen"], strict=True):
            own = Screen(width_cm=float(sc[0]), height_cm=float(sc[1]), camera_offset_cm=float(sc[2]))
            assert np.all(np.abs(own.camera_to_norm(ls.norm_to_camera(tn))) <= 0.5 + 1e-4)
        assert np.all(z["true_eye_to_target_cm"] > 30)
    assert total == man["num_samples"]
