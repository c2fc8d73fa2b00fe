#!/usr/bin/env bash
# Install everything the product needs into this checkout: the Python environment in .venv/
# (pinned by requirements.lock), the npm packages (pinned by package-lock.json), the assets
# generated from them, and the JavaScript bundle.
#   bash scripts/install.sh          # product
#   bash scripts/install.sh --test   # product + test tools (pytest, ruff, httpx, scikit-image, BIDS validator)
set -euo pipefail
cd "$(dirname "$0")/.."

extras=""
[ "${1:-}" = "--test" ] && extras="[test]"

# A new .venv takes about 4 GB, node_modules 0.7 GB, and pip unpacks wheels in the temp folder
# first. Out of space, pip fails halfway with an OSError; say so before starting instead.
free_gb() { df -Pk "$1" 2>/dev/null | awk 'NR == 2 { printf "%d", $4 / 1048576 }'; }
if [ ! -x .venv/bin/python ]; then
  for where in . "${TMPDIR:-/tmp}"; do
    have=$(free_gb "$where")
    if [ -n "$have" ] && [ "$have" -lt 6 ]; then
      echo "install: $(cd "$where" && pwd) has ${have} GB free; a new install needs about 6 GB (Python environment, npm packages, pip's temporary files). Free some space and run again." >&2
      exit 1
    fi
  done
fi

PYTHON=${PYTHON:-python3.11}
command -v "$PYTHON" >/dev/null || PYTHON=python3
if [ ! -x .venv/bin/python ]; then
  echo "==> creating .venv with $($PYTHON --version)"
  "$PYTHON" -m venv .venv
fi
echo "==> Python packages (requirements.lock)"
# setuptools 80.x: the last line that still ships pkg_resources, which tensorflow_hub (pulled in by
# tensorflowjs) imports.
.venv/bin/python -m pip install --quiet --upgrade "pip>=24" "setuptools==80.10.2" wheel
.venv/bin/python -m pip install --quiet -c requirements.lock -e ".${extras}"

echo "==> npm packages (package-lock.json)"
if ! command -v npm >/dev/null; then
  echo "npm is required (Node.js >= 20); on Debian: apt-get install -y nodejs npm" >&2
  exit 1
fi
npm ci --no-audit --no-fund --loglevel=error

echo "==> generated assets and the JS bundle"
.venv/bin/webeyetrack build-assets
npm run --silent build
echo "==> installed. Run: .venv/bin/webeyetrack serve"
