#!/bin/sh
# Installs what the browser test of `shadowlayers view` needs: Debian's
# chromium (when root) and playwright-core in tests/browser (npm ci, without
# any browser download). Never fails the build: whatever cannot be installed
# is reported and the test then skips itself (exit 77).
cd "$(dirname "$0")/.." || exit 0
export PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1

if [ ! -x /usr/bin/chromium ]; then
    if [ "$(id -u)" = 0 ]; then
        echo "deps-browser: installing chromium"
        { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; } \
            >/tmp/deps-browser-apt.log 2>&1 ||
            echo "deps-browser: could not install chromium (offline?); see /tmp/deps-browser-apt.log"
    else
        echo "deps-browser: chromium is missing; as root: apt-get install -y chromium"
    fi
fi

if ! command -v npm >/dev/null 2>&1; then
    if [ "$(id -u)" = 0 ]; then
        echo "deps-browser: installing nodejs and npm"
        { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq nodejs npm; } \
            >>/tmp/deps-browser-apt.log 2>&1 ||
            echo "deps-browser: could not install npm (offline?)"
    else
        echo "deps-browser: npm is missing; as root: apt-get install -y nodejs npm"
    fi
fi

if command -v npm >/dev/null 2>&1; then
    if [ -f tests/browser/node_modules/playwright-core/package.json ] &&
        grep -q "\"version\": \"$(sed -n 's/.*"playwright-core": "\([^"]*\)".*/\1/p' \
            tests/browser/package.json)\"" tests/browser/node_modules/playwright-core/package.json; then
        : # already there, at the pinned version
    else
        echo "deps-browser: npm ci in tests/browser"
        (cd tests/browser && npm ci --no-audit --no-fund --loglevel=error) ||
            echo "deps-browser: npm ci failed (offline?); the browser test will be skipped"
    fi
fi
exit 0
