#!/usr/bin/env bash
# Installs what the sketch pad's end-to-end test (tests/e2e, CTest s2m_e2e) needs on top
# of install-deps.sh (which installs Debian's chromium): Node.js and npm from Debian 12
# when no node is on PATH, then playwright-core exactly as tests/e2e/package-lock.json
# pins it (`npm ci`). The test drives /usr/bin/chromium; it downloads no browser.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  echo "install-e2e: installing nodejs npm"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends nodejs npm
fi
cd tests/e2e
npm ci --no-audit --no-fund
