"""MediaPipe's canonical face model, extracted at build time from the npm ``@mediapipe/face_mesh``.

The geometry pipeline metadata (``geometry_pipeline_metadata_landmarks.binarypb``) sits inside the
package's ``face_mesh_solution_packed_assets.data``; its byte range is listed in
``face_mesh_solution_packed_assets_loader.js``. We read it from there, parse it with the protobuf
definitions that ship in the mediapipe wheel and write ``face_geometry.json`` (used by Python and
JavaScript alike). Nothing is copied by hand.

The canonical model is in centimetres in MediaPipe's own frame (x to the viewer's right, y up,
z towards the viewer). :class:`FaceModel` converts it once to this project's head frame
(x towards the subject's left, y down, z into the head; see :mod:`webeyetrack`).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from webeyetrack import paths

_BINARYPB_NAME = "geometry_pipeline_metadata_landmarks.binarypb"
#: MediaPipe frame -> head frame (a rotation by 180 deg about x).
_MP_TO_HEAD = np.diag([1.0, -1.0, -1.0])


class FaceModelError(RuntimeError):
    """The canonical face model is missing or malformed."""


def _locate_binarypb(npm_dir: Path) -> bytes:
    loader = npm_dir / "face_mesh_solution_packed_assets_loader.js"
    data = npm_dir / "face_mesh_solution_packed_assets.data"
    if not loader.exists() or not data.exists():
        raise FaceModelError(
            f"@mediapipe/face_mesh is not installed under {npm_dir} (run `npm ci` first)"
        )
    text = loader.read_text()
    m = re.search(
        r'"filename":\s*"[^"]*' + re.escape(_BINARYPB_NAME) + r'",\s*"start":\s*(\d+),\s*"end":\s*(\d+)',
        text,
    )
    if not m:
        raise FaceModelError(f"{_BINARYPB_NAME} is not listed in {loader}")
    start, end = int(m.group(1)), int(m.group(2))
    blob = data.read_bytes()[start:end]
    if len(blob) != end - start:
        raise FaceModelError(f"{data} is truncated")
    return blob


def extract_face_geometry(npm_dir: Path | None = None, out: Path | None = None) -> Path:
    """Parse MediaPipe's geometry metadata out of the npm package and write it as JSON.

    The JSON holds, in MediaPipe's own frame and units (cm): ``vertices`` (468x3), ``uv`` (468x2),
    ``triangles`` (898x3 vertex indices) and ``procrustes`` (33 ``[landmark_id, weight]`` pairs).
    """
    from mediapipe.modules.face_geometry.protos import geometry_pipeline_metadata_pb2

    npm_dir = npm_dir or paths.FACE_MESH_NPM_DIR
    out = out or paths.FACE_GEOMETRY_JSON
    meta = geometry_pipeline_metadata_pb2.GeometryPipelineMetadata()
    meta.ParseFromString(_locate_binarypb(npm_dir))
    mesh = meta.canonical_mesh
    # vertex_buffer holds 5 floats per vertex: x, y, z, u, v (vertex_type VERTEX_PT).
    vb = np.asarray(mesh.vertex_buffer, dtype=np.float64).reshape(-1, 5)
    tris = np.asarray(mesh.index_buffer, dtype=np.int64).reshape(-1, 3)
    procrustes = [[int(p.landmark_id), float(p.weight)] for p in meta.procrustes_landmark_basis]
    doc = {
        "source": f"@mediapipe/face_mesh/{_BINARYPB_NAME} (extracted at build time)",
        "frame": "mediapipe canonical: x viewer-right, y up, z towards viewer; cm",
        "vertices": np.round(vb[:, :3], 7).tolist(),
        "uv": np.round(vb[:, 3:5], 7).tolist(),
        "triangles": tris.tolist(),
        "procrustes": procrustes,
    }
    if len(doc["vertices"]) != 468 or len(procrustes) == 0:
        raise FaceModelError(f"unexpected canonical mesh: {len(doc['vertices'])} vertices")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, separators=(",", ":")))
    return out


@dataclass(frozen=True)
class FaceModel:
    """The canonical face in the head frame (cm) plus the weighted landmarks for Procrustes."""

    vertices: np.ndarray  # (468, 3) head frame, cm
    uv: np.ndarray  # (468, 2) texture coordinates
    triangles: np.ndarray  # (898, 3)
    procrustes_ids: np.ndarray  # (33,) landmark indices
    procrustes_weights: np.ndarray  # (33,)

    @classmethod
    def load(cls, path: Path | None = None) -> FaceModel:
        path = Path(path or paths.FACE_GEOMETRY_JSON)
        if not path.exists():
            raise FaceModelError(
                f"{path} does not exist; it is generated at build time by `webeyetrack build-assets`"
            )
        doc = json.loads(path.read_text())
        verts = np.asarray(doc["vertices"], dtype=np.float64) @ _MP_TO_HEAD.T
        pro = np.asarray(doc["procrustes"], dtype=np.float64)
        return cls(
            vertices=verts,
            uv=np.asarray(doc["uv"], dtype=np.float64),
            triangles=np.asarray(doc["triangles"], dtype=np.int64),
            procrustes_ids=pro[:, 0].astype(np.int64),
            procrustes_weights=pro[:, 1],
        )
