#!/usr/bin/env bash
# Draws the pictures of docs/models.md: the last frame of every bundled model as its run ends
# (frame_NNNNNN.png), the default scene zoomed on its tissue, and a wide domain
# (docs/models/wide_channel.pm). Run from anywhere: docs/models/pictures.sh (it builds the
# release binary; the runs take a few minutes). The pictures are deterministic: the same
# binary draws the same bytes.
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release --quiet
bin=target/release/polymorph
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

last_frame() { ls "$1"/frame_*.png | sort | tail -n 1; }

for m in models/*.pm docs/models/wide_channel.pm; do
  name=$(basename "$m" .pm)
  "$bin" run "$m" -o "$out/$name" --quiet
  cp "$(last_frame "$out/$name")" "docs/models/$name.png"
done
"$bin" render "$out/morphogen_growth" --zoom tissue -o "$out/zoom" >/dev/null
cp "$(last_frame "$out/zoom")" docs/models/morphogen_growth_zoom.png
ls -l docs/models/*.png
