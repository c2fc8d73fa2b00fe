"""Where the project's files live. Every path the code needs is derived here, nowhere else."""

from __future__ import annotations

import os
from pathlib import Path

#: Repository root (the package is installed in editable mode from it; Docker copies the tree).
REPO_ROOT = Path(os.environ.get("WEBEYETRACK_ROOT", Path(__file__).resolve().parent.parent))
PACKAGE_DIR = Path(__file__).resolve().parent
#: Files generated at build time from installed npm packages (never edited by hand, not committed).
ASSETS_DIR = PACKAGE_DIR / "assets"
FACE_GEOMETRY_JSON = ASSETS_DIR / "face_geometry.json"
NODE_MODULES = REPO_ROOT / "node_modules"
FACE_MESH_NPM_DIR = NODE_MODULES / "@mediapipe" / "face_mesh"
WEB_DIR = REPO_ROOT / "web"
WEB_DIST = WEB_DIR / "dist"
WEB_PUBLIC = WEB_DIR / "public"
MODELS_TFJS = REPO_ROOT / "models_tfjs"
#: Default data directory of the server (SQLite database, uploads). Overridden by settings.
DEFAULT_DATA_DIR = Path(os.environ.get("WEBEYETRACK_DATA_DIR", REPO_ROOT / "data"))
