#!/usr/bin/env bash
# Regenerate the pictures in docs/figures/ from the shipped examples:
#   bash docs/figures.sh
# Each example's SVG plots are copied as docs/figures/<example>-<plot>.svg.
# CSPR=path/to/cspr uses that binary instead of building the release one.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -z "${CSPR:-}" ]; then
  cargo build --release -q -p cspr-cli
  CSPR=./target/release/cspr
fi
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
rm -f docs/figures/*.svg
for ex in 3dof-elevated-ellipse 6dof-constant-orientation-ellipse 6dof-tilt-combined planar-translation-line planar-circle-rotation \
          3dof-star-point-to-point 3dof-star-path 3dof-sequence 3dof-swing-reach; do
  "$CSPR" plan "examples/$ex.json" -o "$out/$ex" -q || [ $? -eq 3 ]
  for svg in "$out/$ex"/*.svg; do
    cp "$svg" "docs/figures/$ex-$(basename "$svg")"
  done
done
# The regions after point 2 of the star (Figs. 5.3, 5.5).
"$CSPR" region examples/3dof-star-point-to-point.json --after 2 -o "$out/region" -q
cp "$out/region/region.svg" docs/figures/3dof-star-point-to-point-region.svg
# The reach map of docs/point-to-point.md (at most 3 swings).
"$CSPR" region examples/3dof-swing-reach.json --after 1 --swings 3 -o "$out/reach" -q
cp "$out/reach/reach.svg" docs/figures/3dof-swing-reach-reach.svg
# Every figure renders: well-formed, text readable (svg_check in cspr-plan).
ls docs/figures
