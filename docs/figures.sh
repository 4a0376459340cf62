#!/usr/bin/env bash
# Regenerate the pictures in docs/figures/ from the shipped examples:
#   bash docs/figures.sh
# Each example's SVG plots are copied as docs/figures/<example>-<plot>.svg.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p cspr-cli
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for ex in 3dof-elevated-ellipse 6dof-constant-orientation-ellipse 6dof-tilt-combined planar-translation-line planar-circle-rotation \
          3dof-star-point-to-point 3dof-star-path 3dof-sequence; do
  ./target/release/cspr plan "examples/$ex.json" -o "$out/$ex" -q || [ $? -eq 3 ]
  for svg in "$out/$ex"/*.svg; do
    cp "$svg" "docs/figures/$ex-$(basename "$svg")"
  done
done
# The regions after point 2 of the star (Figs. 5.3, 5.5).
./target/release/cspr region examples/3dof-star-point-to-point.json --after 2 -o "$out/region" >/dev/null
cp "$out/region/region.svg" docs/figures/3dof-star-point-to-point-region.svg
ls docs/figures
