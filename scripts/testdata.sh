#!/usr/bin/env bash
# Real LAS, LAZ and COPC files for the tests: the `tests/data` folder of laspy 2.7.0's source
# distribution on PyPI (autzen_trim.laz: 110k real LiDAR points; LAS 1.4 point formats 6-8;
# extra bytes; EVLRs; WKT and GeoTIFF VLRs). laspy is BSD-2-Clause licensed; the files are
# fetched, never committed.
#
# The files are cached outside the tree, in ${VKXFORM_LAS_DATA:-${XDG_CACHE_HOME:-~/.cache}/vkxform/laspy-2.7.0}
# (the folder the tests read), and fetched only when missing. Prints the folder.
set -euo pipefail

version=2.7.0
dest="${VKXFORM_LAS_DATA:-${XDG_CACHE_HOME:-$HOME/.cache}/vkxform/laspy-$version}"
if [ -f "$dest/.complete" ]; then
  echo "testdata: $dest"
  exit 0
fi

python="${PYTHON:-python3}"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
sdist="laspy-$version.tar.gz"
if "$python" -m pip --version >/dev/null 2>&1; then
  "$python" -m pip download -q "laspy==$version" --no-binary :all: --no-deps -d "$tmp" >/dev/null || true
fi
if [ ! -f "$tmp/$sdist" ]; then
  # Without pip: the sdist's address from PyPI's JSON API.
  url=$("$python" - "$version" <<'PY'
import json, sys, urllib.request
v = sys.argv[1]
with urllib.request.urlopen(f"https://pypi.org/pypi/laspy/{v}/json", timeout=60) as r:
    meta = json.load(r)
print(next(u["url"] for u in meta["urls"] if u["packagetype"] == "sdist"))
PY
)
  "$python" - "$url" "$tmp/$sdist" <<'PY'
import sys, urllib.request
urllib.request.urlretrieve(sys.argv[1], sys.argv[2])
PY
fi
mkdir -p "$tmp/x"
tar -xzf "$tmp/$sdist" -C "$tmp/x" "laspy-$version/tests/data"
rm -rf "$dest"
mkdir -p "$(dirname "$dest")"
mv "$tmp/x/laspy-$version/tests/data" "$dest"
touch "$dest/.complete"
echo "testdata: fetched $(find "$dest" -type f \( -iname '*.las' -o -iname '*.laz' \) | wc -l) LAS/LAZ files into $dest"
