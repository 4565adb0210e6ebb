#!/bin/sh
# Installs what the compositor tests need: Debian's blender (3.4), oiiotool
# (openimageio-tools) and xvfb (for the README's compositor screenshot), when
# root. Never fails the build: whatever cannot be installed is reported and
# the tests that need it skip themselves (exit 77).
missing=""
for p in blender openimageio-tools xvfb xauth; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
if [ "$(id -u)" = 0 ]; then
    echo "deps-compositors: installing$missing"
    { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $missing; } \
        >/tmp/deps-compositors-apt.log 2>&1 ||
        echo "deps-compositors: could not install$missing (offline?); see /tmp/deps-compositors-apt.log"
else
    echo "deps-compositors: missing$missing; as root: apt-get install -y --no-install-recommends$missing"
fi
exit 0
