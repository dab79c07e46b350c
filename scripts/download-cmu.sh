#!/usr/bin/env bash
# Downloads the full CMU Graphics Lab motion-capture collection (ASF/AMC, about 1 GB
# unpacked) for users with internet access, then indexes it. The tests never run this.
#   bash scripts/download-cmu.sh [DEST]      (default: cmu-mocap/ in the current folder)
# The data is free for all uses; CMU asks publications to acknowledge mocap.cs.cmu.edu
# and NSF EIA-0196217. It may not be resold, even converted.
set -euo pipefail
dest=${1:-cmu-mocap}
url=http://mocap.cs.cmu.edu/allasfamc.zip
mkdir -p "$dest"
if [ ! -f "$dest/allasfamc.zip" ]; then
  if command -v curl >/dev/null; then curl -fL -o "$dest/allasfamc.zip.part" "$url"
  else wget -O "$dest/allasfamc.zip.part" "$url"; fi
  mv "$dest/allasfamc.zip.part" "$dest/allasfamc.zip"
fi
command -v unzip >/dev/null || { echo "download-cmu: needs unzip (apt-get install unzip)" >&2; exit 1; }
unzip -q -o "$dest/allasfamc.zip" -d "$dest"
app=$(dirname "$0")/../build/app/sketch2mocap
if [ -x "$app" ]; then
  "$app" index "$dest" -o "$dest/cmu.s2m"
  echo "database: $dest/cmu.s2m"
else
  echo "downloaded to $dest; build first (bash scripts/build.sh), then: sketch2mocap index $dest -o cmu.s2m"
fi
