#!/usr/bin/env bash
# Downloads the full CMU Graphics Lab motion-capture collection (ASF/AMC, about 1 GB
# unpacked) for users with internet access, then indexes it. The tests never run this.
#   bash scripts/download-cmu.sh [DEST]      (default: cmu-mocap/ in the current folder)
# The data is free for all uses; CMU asks publications to acknowledge mocap.cs.cmu.edu
# and NSF EIA-0196217. It may not be resold, even converted.
set -euo pipefail
dest=${1:-cmu-mocap}
url=http://mocap.cs.cmu.edu/allasfamc.zip
# The trial descriptions (B. Hahne's listing of CMU's index pages, as redistributed by
# una-dinosauria/cmu-mocap at a fixed commit): `index` reads cmu-mocap-index.txt from the
# indexed folder or any folder above it, so every clip gets its description.
index_url=https://raw.githubusercontent.com/una-dinosauria/cmu-mocap/34e1472e5b8c/cmu-mocap-index-text.txt
fetch() {  # URL FILE
  if command -v curl >/dev/null; then curl -fL -o "$2.part" "$1"
  else wget -O "$2.part" "$1"; fi
  mv "$2.part" "$2"
}
mkdir -p "$dest"
[ -f "$dest/allasfamc.zip" ] || fetch "$url" "$dest/allasfamc.zip"
[ -f "$dest/cmu-mocap-index.txt" ] || fetch "$index_url" "$dest/cmu-mocap-index.txt" ||
  echo "download-cmu: could not fetch the descriptions; clips will have none" >&2
command -v unzip >/dev/null || { echo "download-cmu: needs unzip (apt-get install unzip)" >&2; exit 1; }
unzip -q -o "$dest/allasfamc.zip" -d "$dest"
app=$(dirname "$0")/../build/app/sketch2mocap
if [ -x "$app" ]; then
  "$app" index "$dest" -o "$dest/cmu.s2m"
  echo "database: $dest/cmu.s2m"
else
  echo "downloaded to $dest; build first (bash scripts/build.sh), then: sketch2mocap index $dest -o cmu.s2m"
fi
