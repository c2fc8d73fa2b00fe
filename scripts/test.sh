#!/usr/bin/env bash
# Install what the tests need and run every suite: lint, pytest, JS unit tests (node --test) and
# browser tests (Playwright driving Debian's Chromium, fake webcam, only 127.0.0.1 reachable).
set -euo pipefail
cd "$(dirname "$0")/.."

need_apt=()
command -v chromium >/dev/null || need_apt+=(chromium)
command -v pg_ctlcluster >/dev/null || [ -x /usr/lib/postgresql/15/bin/initdb ] || need_apt+=(postgresql)
if [ ${#need_apt[@]} -gt 0 ]; then
  echo "==> apt-get install ${need_apt[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need_apt[@]}" >/dev/null
fi

bash scripts/install.sh --test

echo "==> lint"
.venv/bin/ruff check .
npx --no-install eslint .
echo "==> pytest"
# includes the participant-page end-to-end test with the real tracker library (about a minute)
WEBEYETRACK_E2E_TRACKER=1 .venv/bin/python -m pytest -q
echo "==> JS unit tests"
node --test web/test/unit/
echo "==> browser tests"
node --test --test-concurrency=1 web/test/browser/
echo "==> all suites passed"
