#!/usr/bin/env bash
# Compile every example and render its assembly and singularity map into docs/images/.
# Needs matplotlib for the shaded 3-D pictures: pip install ".[docs]"
set -euo pipefail
cd "$(dirname "$0")/.."
out="$(mktemp -d)"
for f in examples/*.mperl; do
  s="$(basename "$f" .mperl)"
  mperlc "$f" -o "$out/$s" >/dev/null
  python docs/render_assembly.py "$out/$s/${s}_assembly.stl" "docs/images/${s}_assembly.png"
  cp "$out/$s/${s}_singularities.png" docs/images/
done
rm -rf "$out"
