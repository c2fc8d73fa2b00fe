"""Contract-(2) training shards: read (streaming), write, and split by subject.

A shard directory holds ``manifest.json`` (``"format": "webeyetrack-shards/1"``) and
``shard-XXXXX.npz`` files; see the project's shared contract (2) for every field and its units.
:class:`ShardDataset` loads every small per-frame array of all shards up front (a few hundred bytes a
frame) and reads the big ``patch`` array one shard at a time, so training streams from disk.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FORMAT = "webeyetrack-shards/1"
PATCH_SHAPE = (128, 512, 3)

#: Per-frame fields of a shard, with dtype and trailing shape (None = free width).
FIELDS: dict[str, tuple[str, tuple]] = {
    "patch": ("uint8", PATCH_SHAPE),
    "head_R": ("float32", (3, 3)),
    "face_origin_cm": ("float32", (3,)),
    "target_norm": ("float32", (2,)),
    "target_cm": ("float32", (2,)),
    "eye_features": ("float32", (None,)),
    "ear": ("float32", (2,)),
    "subject": ("U", ()),
    "frame_id": ("int64", ()),
    "true_head_R": ("float32", (3, 3)),
    "true_face_origin_cm": ("float32", (3,)),
    "true_eye_to_target_cm": ("float32", ()),
    "pose_group": ("int32", ()),
}

FIELD_DESCRIPTIONS = {
    "patch": "uint8 (n,128,512,3) RGB eye patch warped by the geometry core from MediaPipe landmarks",
    "head_R": "float32 (n,3,3) estimated head rotation, head frame -> camera frame",
    "face_origin_cm": "float32 (n,3) estimated face origin, camera frame, cm",
    "target_norm": "float32 (n,2) true point of gaze, normalised [-0.5,0.5], +x right, +y down",
    "target_cm": "float32 (n,2) true point of gaze, cm from the screen's top-left",
    "eye_features": "float32 (n,F) landmark-derived eye features from FrameGeometry (F may be 0)",
    "ear": "float32 (n,2) eye aspect ratio (right, left)",
    "subject": "str (n,) subject id",
    "frame_id": "int64 (n,) frame id within the dataset",
    "true_head_R": "float32 (n,3,3) true head rotation, head -> camera",
    "true_face_origin_cm": "float32 (n,3) true face origin, camera frame, cm",
    "true_eye_to_target_cm": "float32 (n,) mean distance from the true eye centres to the target, cm",
    "pose_group": "int32 (n,) head-pose cluster id within the subject",
}

META_FIELDS = [f for f in FIELDS if f != "patch"]


class ShardFormatError(ValueError):
    """A shard directory that does not follow contract (2)."""


def write_shard_dir(
    out_dir: str | Path,
    arrays: dict[str, np.ndarray],
    shard_size: int = 256,
    generator: dict | None = None,
    dropped: dict | None = None,
) -> Path:
    """Write ``arrays`` (every field of :data:`FIELDS`, same first dimension) as a shard directory.

    Used by the real-dataset converters and by the tests; the synthetic engine writes the same format.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    n = _check_arrays(arrays, "write_shard_dir")
    shards = []
    for s, start in enumerate(range(0, n, shard_size)):
        name = f"shard-{s:05d}.npz"
        part = {k: np.asarray(v)[start : start + shard_size] for k, v in arrays.items()}
        np.savez_compressed(out / name, **part)
        shards.append({"file": name, "num_samples": int(len(part["patch"]))})
    manifest = {
        "format": FORMAT,
        "num_samples": n,
        "patch_shape": list(PATCH_SHAPE),
        "shards": shards,
        "subjects": sorted({str(x) for x in arrays["subject"]}),
        "fields": FIELD_DESCRIPTIONS,
        "generator": generator or {},
    }
    if dropped:
        manifest["dropped"] = dropped
    (out / "manifest.json").write_text(json.dumps(manifest, indent=2))
    return out


def _check_arrays(arrays: dict[str, np.ndarray], where: str) -> int:
    missing = [f for f in FIELDS if f not in arrays]
    if missing:
        raise ShardFormatError(f"{where}: missing fields {missing}")
    n = len(arrays["patch"])
    for name, (dtype, shape) in FIELDS.items():
        a = np.asarray(arrays[name])
        if len(a) != n:
            raise ShardFormatError(f"{where}: field {name} has {len(a)} rows, patch has {n}")
        if dtype != "U" and a.dtype != np.dtype(dtype):
            raise ShardFormatError(f"{where}: field {name} has dtype {a.dtype}, expected {dtype}")
        if dtype == "U" and a.dtype.kind != "U":
            raise ShardFormatError(f"{where}: field {name} must be a str array, got {a.dtype}")
        tail = a.shape[1:]
        if len(tail) != len(shape) or any(s is not None and s != t for s, t in zip(shape, tail, strict=False)):
            raise ShardFormatError(f"{where}: field {name} has shape {a.shape}, expected (n,{shape})")
    return n


@dataclass
class Frames:
    """Per-frame metadata of a pooled dataset (everything except the patches), row-aligned."""

    shard_file: np.ndarray  #: (N,) index into ``ShardDataset.shard_paths``
    shard_row: np.ndarray  #: (N,) row within that shard
    arrays: dict[str, np.ndarray]

    def __len__(self) -> int:
        return len(self.shard_row)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays[name]


class ShardDataset:
    """All frames of one or more shard directories; patches are read lazily, a shard at a time."""

    def __init__(self, dirs: Sequence[str | Path]):
        if not dirs:
            raise ShardFormatError("no shard directories given")
        self.dirs = [Path(d) for d in dirs]
        self.manifests: list[dict] = []
        self.shard_paths: list[Path] = []
        cols: dict[str, list[np.ndarray]] = {f: [] for f in META_FIELDS}
        files, rows = [], []
        for d in self.dirs:
            man_path = d / "manifest.json"
            if not man_path.is_file():
                raise ShardFormatError(f"{d}: no manifest.json (is this a `webeyetrack synth dataset` output?)")
            man = json.loads(man_path.read_text())
            if man.get("format") != FORMAT:
                raise ShardFormatError(f"{man_path}: format {man.get('format')!r}, expected {FORMAT!r}")
            if tuple(man.get("patch_shape", ())) != PATCH_SHAPE:
                raise ShardFormatError(f"{man_path}: patch_shape {man.get('patch_shape')}, expected {PATCH_SHAPE}")
            self.manifests.append(man)
            for sh in man["shards"]:
                p = d / sh["file"]
                if not p.is_file():
                    raise ShardFormatError(f"{man_path}: lists {sh['file']} which does not exist")
                with np.load(p) as z:
                    missing = [f for f in FIELDS if f not in z.files]
                    if missing:
                        raise ShardFormatError(f"{p}: missing fields {missing}")
                    n = len(z["subject"])
                    for f in META_FIELDS:
                        cols[f].append(np.asarray(z[f]))
                files.append(np.full(n, len(self.shard_paths), dtype=np.int32))
                rows.append(np.arange(n, dtype=np.int64))
                self.shard_paths.append(p)
        if not files:
            raise ShardFormatError(f"{self.dirs}: no shards")
        arrays = {}
        for f, parts in cols.items():
            if f == "eye_features":
                widths = {p.shape[1] for p in parts}
                if len(widths) > 1:
                    raise ShardFormatError(f"eye_features width differs between shards: {sorted(widths)}")
            arrays[f] = np.concatenate(parts)
        arrays["subject"] = arrays["subject"].astype(str)
        self.frames = Frames(np.concatenate(files), np.concatenate(rows), arrays)
        self._cache: tuple[int, np.ndarray] | None = None

    def __len__(self) -> int:
        return len(self.frames)

    @property
    def subjects(self) -> list[str]:
        return sorted(set(self.frames["subject"].tolist()))

    def _shard_patches(self, i: int) -> np.ndarray:
        if self._cache is None or self._cache[0] != i:
            with np.load(self.shard_paths[i]) as z:
                self._cache = (i, np.asarray(z["patch"]))
        return self._cache[1]

    def patches(self, indices: np.ndarray) -> np.ndarray:
        """uint8 patches (len(indices), 128, 512, 3) of the given frame indices, in that order."""
        idx = np.asarray(indices, dtype=np.int64)
        out = np.empty((len(idx), *PATCH_SHAPE), dtype=np.uint8)
        files = self.frames.shard_file[idx]
        for f in np.unique(files):
            sel = np.nonzero(files == f)[0]
            out[sel] = self._shard_patches(int(f))[self.frames.shard_row[idx[sel]]]
        return out

    def iter_shard_chunks(self, indices: np.ndarray, rng: np.random.Generator | None) -> Iterator[np.ndarray]:
        """Yield ``indices`` grouped by shard (shard order and within-shard order shuffled if ``rng``)."""
        idx = np.asarray(indices, dtype=np.int64)
        files = self.frames.shard_file[idx]
        order = np.unique(files)
        if rng is not None:
            order = rng.permutation(order)
        for f in order:
            chunk = idx[files == f]
            if rng is not None:
                chunk = rng.permutation(chunk)
            yield chunk

    def indices_for(self, subjects: Sequence[str], max_per_subject: int = 0, seed: int = 0) -> np.ndarray:
        """Frame indices of ``subjects`` (optionally at most ``max_per_subject`` each, chosen by seed)."""
        subj = self.frames["subject"]
        rng = np.random.default_rng(seed)
        out = []
        for s in subjects:
            ids = np.nonzero(subj == s)[0]
            if max_per_subject and len(ids) > max_per_subject:
                ids = np.sort(rng.choice(ids, max_per_subject, replace=False))
            out.append(ids)
        return np.concatenate(out) if out else np.zeros(0, dtype=np.int64)


def split_subjects(
    subjects: Sequence[str], val_fraction: float, test_fraction: float, seed: int = 0
) -> dict[str, list[str]]:
    """Person-independent split: each subject goes wholly to train, val or test.

    Order is a seeded hash of the subject id, so adding subjects does not reshuffle the others.
    With at least 3 subjects, val and test get at least one each when their fraction is > 0.
    """
    subs = sorted(set(subjects))
    if not subs:
        raise ValueError("split_subjects: no subjects")
    key = [hashlib.sha256(f"{seed}:{s}".encode()).hexdigest() for s in subs]
    ordered = [s for _, s in sorted(zip(key, subs, strict=True))]
    n = len(ordered)
    n_test = int(round(n * test_fraction))
    n_val = int(round(n * val_fraction))
    if n >= 3:
        n_test = max(n_test, 1 if test_fraction > 0 else 0)
        n_val = max(n_val, 1 if val_fraction > 0 else 0)
    if n_test + n_val >= n:
        raise ValueError(f"split_subjects: {n} subjects are too few for val={val_fraction}, test={test_fraction}")
    return {
        "test": sorted(ordered[:n_test]),
        "val": sorted(ordered[n_test : n_test + n_val]),
        "train": sorted(ordered[n_test + n_val :]),
    }


#: The synthetic engine's subject ids: ``<identity>-v<variation>`` (config ``data.identity_pattern``).
IDENTITY_PATTERN = r"^(.+)-v\d+$"


def subject_identity(subject: str, pattern: str = IDENTITY_PATTERN) -> str:
    """The source identity of a subject id: group 1 of ``pattern`` (``data.identity_pattern``), or
    the id itself when it does not match."""
    m = re.match(pattern, subject)
    return m.group(1) if m else subject


def split_by_identity(
    subjects: Sequence[str], holdout: Sequence[str], val_fraction: float, seed: int = 0,
    pattern: str = IDENTITY_PATTERN,
) -> dict[str, list[str]]:
    """Identity-held-out split: every subject of the ``holdout`` identities is a test subject;
    the other identities' subjects are split into train and val as :func:`split_subjects` does.

    Fails when a held-out identity has no subject (a typo would otherwise test on nothing) or when
    no other identity is left to train on."""
    subs = sorted(set(subjects))
    ident = {s: subject_identity(s, pattern) for s in subs}
    known = sorted(set(ident.values()))
    missing = sorted(set(holdout) - set(known))
    if missing:
        raise ValueError(f"holdout_identities {missing} have no subject in the data (identities: {known})")
    test = [s for s in subs if ident[s] in holdout]
    rest = [s for s in subs if ident[s] not in holdout]
    if not rest:
        raise ValueError(f"holding out {sorted(holdout)} leaves no identity to train on (identities: {known})")
    split = split_subjects(rest, val_fraction, 0.0, seed)
    split["test"] = test
    return split


def make_split(subjects: Sequence[str], data_cfg) -> dict[str, list[str]]:
    """The run's subject split from its ``data`` config: identity-held-out when
    ``holdout_identities`` is set, otherwise person-independent (:func:`split_subjects`)."""
    if data_cfg.holdout_identities:
        return split_by_identity(subjects, data_cfg.holdout_identities, data_cfg.val_fraction,
                                 data_cfg.split_seed, data_cfg.identity_pattern)
    return split_subjects(subjects, data_cfg.val_fraction, data_cfg.test_fraction, data_cfg.split_seed)


def screen_size_cm(frames: Frames) -> np.ndarray:
    """Screen (width, height) in cm, least-squares from target_cm = size * (target_norm + 0.5)."""
    u = frames["target_norm"].astype(np.float64) + 0.5
    c = frames["target_cm"].astype(np.float64)
    size = (u * c).sum(0) / np.maximum((u * u).sum(0), 1e-12)
    if not np.all(np.isfinite(size)) or np.any(size <= 0):
        raise ValueError("cannot infer the screen size from target_cm and target_norm")
    return size.astype(np.float32)
