#!/usr/bin/env bash
# Install Debian's Chromium and ChromeDriver for the viewer's real-browser test
# (tests/test_viewer.py, marker `browser`). Idempotent: does nothing when both are present.
# Nothing is downloaded outside apt: selenium is pointed at /usr/bin/chromedriver.
set -euo pipefail

if [ -x /usr/bin/chromium ] && [ -x /usr/bin/chromedriver ]; then
  echo "install-browser: chromium and chromedriver already installed"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  SUDO="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q chromium chromium-driver
/usr/bin/chromium --version
/usr/bin/chromedriver --version
