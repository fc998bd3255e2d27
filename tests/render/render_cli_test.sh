#!/usr/bin/env bash
# End to end: `nacre raymap` and `nacre render` write what they say (exrheader reads the images with their
# R, G, B channels and chromaticities; the same seed gives the same image on any thread count), and every
# bad input exits 2 with one line naming what is wrong: scene errors by JSON path, a missing EXR, an EXR
# that is not 2:1, a spectral EXR with a malformed or repeated wavelength, a size that cannot be allocated, OBJ indices out of range, a ray map of another version,
# a truncated or corrupt one; `nacre export` (an RGL measured-BSDF file) and its bad options.
# Usage: render_cli_test.sh NACRE DATA_DIR
source "$(dirname "$0")/../cli/lib.sh"
paints=$data/paints

scene() {  # scene FILE ENVIRONMENT OBJECTS [CAMERA]
  local camera=${4:-}
  [[ -n $camera ]] || camera='{ "position": [0, 0.6, 4], "target": [0, 0, 0], "fov_deg": 30, "width": 32, "height": 24 }'
  cat >"$1" <<JSON
{ "schema": "nacre.scene/1",
  "camera": $camera,
  "light": { "environment": $2, "sun": { "direction": [0.3, 0.8, 0.5] }, "samples": 8 },
  "objects": $3 }
JSON
}
split='[{ "shape": "split_sphere", "center": [0, 0, 0], "radius": 1, "paint": "a.json", "paint_b": "b.json" },
        { "shape": "panel", "center": [0, -1, 0], "normal": [0, 1, 0], "size": [6, 6], "material": "grey" }]'
cp "$paints/ershov_pearl_over_blue.json" "$tmp/a.json"
cp "$paints/white_pearl.json" "$tmp/b.json"
scene "$tmp/s.json" '{ "builtin": "booth" }' "$split"

# A ray map, reshaded; the image has R, G, B floats and the chromaticities (Rec.709, D65).
expect_ok "^$tmp/s.raymap: 32 x 24 pixels, " raymap --scene "$tmp/s.json" --out "$tmp/s.raymap" --threads 1
expect_ok "^$tmp/s.exr: 32 x 24, " render --raymap "$tmp/s.raymap" --out "$tmp/s.exr" --png "$tmp/s.png" --threads 2
if command -v exrheader >/dev/null; then
  exrheader "$tmp/s.exr" >"$tmp/h.txt" 2>&1 || { echo "FAIL: exrheader: $(cat "$tmp/h.txt")"; fail=1; }
  for want in 'R, 32-bit floating-point' 'G, 32-bit floating-point' 'B, 32-bit floating-point' \
              'chromaticities (type chromaticities)' 'red   (0.64 0.33)' 'white (0.3127 0.329)' \
              'whiteLuminance (type float): 1'; do
    grep -qF -- "$want" "$tmp/h.txt" || { echo "FAIL: exrheader lacks '$want': $(cat "$tmp/h.txt")"; fail=1; }
  done
else
  echo "FAIL: exrheader (Debian openexr) is not installed: scripts/setup"; fail=1
fi
# --spectral adds the Spectral OpenEXR layers (Fichet, Pacanowski & Wilkie 2021): S0.<nm>nm and the layout's attributes.
expect_ok "^$tmp/sp.exr: 32 x 24, " render --raymap "$tmp/s.raymap" --out "$tmp/sp.exr" --spectral
if command -v exrheader >/dev/null; then
  exrheader "$tmp/sp.exr" >"$tmp/h.txt" 2>&1
  for want in 'S0.380,000000nm, 32-bit floating-point' 'S0.780,000000nm, 32-bit floating-point' 'R, 32-bit floating-point' \
              'spectralLayoutVersion (type string): "1.0"' 'emissiveUnits (type string): "W.m^-2.sr^-1"'; do
    grep -qF -- "$want" "$tmp/h.txt" || { echo "FAIL: exrheader lacks '$want': $(cat "$tmp/h.txt")"; fail=1; }
  done
  [[ $(grep -c 'S0\.[0-9]*,000000nm' "$tmp/h.txt") == 41 ]] || { echo "FAIL: expected 41 spectral channels"; fail=1; }
fi
[[ $(head -c 8 "$tmp/s.png" | od -An -c | tr -d ' ') == '211PNG\r\n032\n' ]] || { echo "FAIL: not a PNG: $tmp/s.png"; fail=1; }
# Traced on the spot with 1 or 2 threads: the same bytes; --paint replaces the left halves' paint.
expect_ok "^$tmp/t1.exr: " render --scene "$tmp/s.json" --out "$tmp/t1.exr" --threads 1
expect_ok "^$tmp/t2.exr: " render --scene "$tmp/s.json" --out "$tmp/t2.exr" --threads 2
cmp -s "$tmp/t1.exr" "$tmp/s.exr" || { echo "FAIL: render --scene differs from raymap + render"; fail=1; }
cmp -s "$tmp/t1.exr" "$tmp/t2.exr" || { echo "FAIL: the image depends on the thread count"; fail=1; }
expect_ok "^$tmp/p.exr: " render --raymap "$tmp/s.raymap" --paint "$paints/solid_blue.json" --out "$tmp/p.exr"
cmp -s "$tmp/p.exr" "$tmp/s.exr" && { echo "FAIL: --paint changed nothing"; fail=1; }

# The command line.
expect_bad '^nacre: give exactly one of --raymap and --scene' render --out "$tmp/x.exr"
expect_bad '^nacre: give exactly one of --raymap and --scene' render --raymap "$tmp/s.raymap" --scene "$tmp/s.json" --out "$tmp/x.exr"
expect_bad '^nacre: --resolution-deg: 0 is not in \[0.01, 10\]' raymap --scene "$tmp/s.json" --out "$tmp/x.raymap" --resolution-deg 0
expect_bad "^nacre: $tmp/none.json: cannot open the file" render --raymap "$tmp/s.raymap" --paint "$tmp/none.json" --out "$tmp/x.exr"

# Scene errors name the file and the JSON path.
scene "$tmp/bad.json" '{ "builtin": "booth", "colour": 1 }' "$split"
expect_bad "^nacre: $tmp/bad.json: light.environment.colour: unknown field; expected one of: builtin, radiance, scale, rotation_deg" raymap --scene "$tmp/bad.json" --out "$tmp/x.raymap"
scene "$tmp/bad.json" '{ "builtin": "disco" }' "$split"
expect_bad "^nacre: $tmp/bad.json: light.environment.builtin: 'disco' is not one of the expected booth, sky, uniform" raymap --scene "$tmp/bad.json" --out "$tmp/x.raymap"
scene "$tmp/bad.json" '{ "builtin": "booth" }' '[{ "shape": "sphere", "radius": "big" }]'
expect_bad "^nacre: $tmp/bad.json: objects\[0\].radius: expected a number in (0, 1e+06\], got a string" raymap --scene "$tmp/bad.json" --out "$tmp/x.raymap"
printf '{"schema": "nacre.scene/1", "objects": [' >"$tmp/bad.json"
expect_bad "^nacre: $tmp/bad.json: line 1, column 41: JSON syntax error" raymap --scene "$tmp/bad.json" --out "$tmp/x.raymap"
# A size that cannot be allocated is refused before anything is.
scene "$tmp/big.json" '{ "builtin": "booth" }' "$split" '{ "width": 1e6, "height": 480 }'
expect_bad "^nacre: $tmp/big.json: camera.width: 1e+06 is outside \[1, 16384\]" raymap --scene "$tmp/big.json" --out "$tmp/x.raymap"
scene "$tmp/big.json" '{ "builtin": "booth" }' "$split" '{ "width": 16384, "height": 16384, "samples_per_pixel": 256 }'
expect_bad "^nacre: $tmp/big.json: camera: width x height x samples_per_pixel x (light.samples + 2) = " raymap --scene "$tmp/big.json" --out "$tmp/x.raymap"

# Environment files: missing, not 2:1 (this test's own 32 x 24 image), not OpenEXR.
scene "$tmp/e.json" '{ "file": "none.exr" }' "$split"
expect_bad "^nacre: $tmp/e.json: light.environment.file: $tmp/none.exr: cannot open the file" raymap --scene "$tmp/e.json" --out "$tmp/x.raymap"
scene "$tmp/e.json" '{ "file": "s.exr", "scale": 2 }' "$split"
expect_bad "^nacre: $tmp/e.json: light.environment.file: $tmp/s.exr: 32 x 24 is not a latitude-longitude image; expected a width twice the height" raymap --scene "$tmp/e.json" --out "$tmp/x.raymap"
printf 'not an exr' >"$tmp/junk.exr"
scene "$tmp/e.json" '{ "file": "junk.exr" }' "$split"
expect_bad "^nacre: $tmp/e.json: light.environment.file: $tmp/junk.exr: cannot read the OpenEXR image: " raymap --scene "$tmp/e.json" --out "$tmp/x.raymap"
# A 2:1 image of our own is a usable environment.
scene "$tmp/wide.json" '{ "builtin": "sky" }' "$split" '{ "width": 16, "height": 8 }'
expect_ok "^$tmp/wide.exr: 16 x 8" render --scene "$tmp/wide.json" --out "$tmp/wide.exr"
scene "$tmp/e.json" '{ "file": "wide.exr", "rotation_deg": 90 }' "$split"
expect_ok "^$tmp/x.raymap: 32 x 24 pixels" raymap --scene "$tmp/e.json" --out "$tmp/x.raymap"

# A spectral environment (Spectral OpenEXR, Fichet, Pacanowski & Wilkie 2021): our own --spectral image,
# R, G, B beside the S0.<nm>nm channels; the spectral ones are used, and the basis is reported. A channel
# name that is not a wavelength, or two channels of one wavelength, are refused with one line.
expect_ok "^$tmp/wide-sp.exr: 16 x 8" render --scene "$tmp/wide.json" --out "$tmp/wide-sp.exr" --spectral
scene "$tmp/e.json" '{ "file": "wide-sp.exr" }' "$split"
expect_ok "^$tmp/x.raymap: 32 x 24 pixels, .*; spectral light in [1-8] basis spectra, relative residual " raymap --scene "$tmp/e.json" --out "$tmp/x.raymap"
expect_ok "^$tmp/x.exr: 32 x 24, " render --raymap "$tmp/x.raymap" --out "$tmp/x.exr"
# The names are in the header, uncompressed: changed in place, same length.
perl -0pe 's/S0\.550,000000nm/S0.55O,000000nm/' "$tmp/wide-sp.exr" >"$tmp/bad-sp.exr"
scene "$tmp/e.json" '{ "file": "bad-sp.exr" }' "$split"
expect_bad "^nacre: $tmp/e.json: light.environment.file: $tmp/bad-sp.exr: channel S0.55O,000000nm is not a Spectral OpenEXR emissive channel; expected S0.<wavelength>nm with a decimal comma, such as S0.550,000000nm$" raymap --scene "$tmp/e.json" --out "$tmp/x.raymap"
perl -0pe 's/S0\.560,000000nm/S0.0550,00000nm/' "$tmp/wide-sp.exr" >"$tmp/bad-sp.exr"
expect_bad "^nacre: $tmp/e.json: light.environment.file: $tmp/bad-sp.exr: channels S0.0550,00000nm and S0.550,000000nm have the same wavelength; expected one channel per wavelength$" raymap --scene "$tmp/e.json" --out "$tmp/x.raymap"

# OBJ meshes: indices out of range, a missing file.
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 7\n' >"$tmp/bad.obj"
scene "$tmp/m.json" '{ "builtin": "booth" }' '[{ "shape": "mesh", "file": "bad.obj", "paint": "a.json" }]'
expect_bad "^nacre: $tmp/m.json: objects\[0\].file: $tmp/bad.obj: face 2 uses vertex 7; expected an index in \[1, 3\]" raymap --scene "$tmp/m.json" --out "$tmp/x.raymap"
scene "$tmp/m.json" '{ "builtin": "booth" }' '[{ "shape": "mesh", "file": "none.obj", "paint": "a.json" }]'
expect_bad "^nacre: $tmp/m.json: objects\[0\].file: $tmp/none.obj: cannot open the file" raymap --scene "$tmp/m.json" --out "$tmp/x.raymap"

# Ray maps of another version, truncated, corrupt, or not ray maps at all.
cp "$tmp/s.raymap" "$tmp/v1.raymap"
printf '\x01' | dd of="$tmp/v1.raymap" bs=1 seek=8 conv=notrunc status=none
expect_bad "^nacre: $tmp/v1.raymap: ray map version 1; this nacre reads version 3 (rebuild it with nacre raymap)" render --raymap "$tmp/v1.raymap" --out "$tmp/x.exr"
head -c 1000 "$tmp/s.raymap" >"$tmp/short.raymap"
expect_bad "^nacre: $tmp/short.raymap: truncated: 968 bytes of data, the header announces " render --raymap "$tmp/short.raymap" --out "$tmp/x.exr"
cp "$tmp/s.raymap" "$tmp/flip.raymap"
printf '\xff' | dd of="$tmp/flip.raymap" bs=1 seek=500 conv=notrunc status=none
expect_bad "^nacre: $tmp/flip.raymap: corrupt: the checksum does not match the data" render --raymap "$tmp/flip.raymap" --out "$tmp/x.exr"
expect_bad "^nacre: $tmp/s.json: not a Nacre ray map" render --raymap "$tmp/s.json" --out "$tmp/x.exr"
expect_bad "^nacre: $tmp: is a directory; expected a file" render --raymap "$tmp" --out "$tmp/x.exr"
# --sparkle: a close-up (the scene in mm) traced with the glints' records and rendered with them; a ray map
# without them, a paint without flakes (a note, no glints), a bad limit and a bad unit.
cat >"$tmp/close.json" <<JSON
{ "schema": "nacre.scene/1", "unit_mm": 1,
  "camera": { "position": [0, 30, 40], "target": [0, 0, 0], "fov_deg": 4, "width": 16, "height": 12 },
  "light": { "environment": { "builtin": "booth" }, "sun": { "direction": [0, 0.7, -0.71] }, "samples": 8 },
  "objects": [ { "shape": "panel", "center": [0, 0, 0], "normal": [0, 1, 0], "size": [60, 60], "paint": "a.json" } ] }
JSON
cp "$paints/silver_metallic.json" "$tmp/a.json"
expect_ok "; 192 glint records$" raymap --scene "$tmp/close.json" --out "$tmp/close.raymap" --sparkle --threads 2
expect_ok "^glints: 0 pixels show their flakes (median [0-9.]* a footprint), .*; 192 pixels shaded smoothly with the sun.s glints alone, their footprints holding more than 1024 flakes" \
  render --raymap "$tmp/close.raymap" --sparkle --out "$tmp/close.exr" --threads 2
expect_ok "^glints: 192 pixels show their flakes (median " render --raymap "$tmp/close.raymap" --sparkle --max-flakes-per-pixel 4096 --out "$tmp/close.exr" --threads 2
expect_ok "^glints: 0 pixels show their flakes .*; 192 pixels shaded smoothly with the sun.s glints alone, their footprints holding more than 1 flakes" \
  render --raymap "$tmp/close.raymap" --sparkle --max-flakes-per-pixel 1 --out "$tmp/close.exr" --threads 2
expect_exit 0 "^render: note: $paints/solid_blue.json has no flakes: no glints on it$" \
  render --raymap "$tmp/close.raymap" --sparkle --paint "$paints/solid_blue.json" --out "$tmp/close.exr" --threads 2
expect_bad "^nacre: --sparkle: $tmp/s.raymap has no glint records; trace it with nacre raymap --sparkle$" \
  render --raymap "$tmp/s.raymap" --sparkle --out "$tmp/x.exr"
expect_bad '^nacre: --max-flakes-per-pixel: 0 is not in \[1, 1e+07\]' render --raymap "$tmp/close.raymap" --sparkle --max-flakes-per-pixel 0 --out "$tmp/x.exr"
sed 's/"unit_mm": 1,/"unit_mm": 0,/' "$tmp/close.json" >"$tmp/unit.json"
expect_bad "^nacre: $tmp/unit.json: unit_mm: 0 is outside \[0.001, 1e+07\]" raymap --scene "$tmp/unit.json" --out "$tmp/x.raymap"
# `nacre export`: an RGL measured-BSDF file (small, to be quick), read back by its magic; every bad option
# exits 2 with one line naming it.
expect_exit 0 "^nacre: export: $tmp/p.bsdf: rgl-bsdf, 10 fields, spectra 1 x 32 x 41 x 8 x 8, " \
  export --paint "$paints/solid_blue.json" --out "$tmp/p.bsdf" --resolution 8 --threads 2
[[ $(head -c 11 "$tmp/p.bsdf") == tensor_file ]] || { echo "FAIL: not a tensor file: $tmp/p.bsdf"; fail=1; }
expect_bad '^nacre: --format: unknown format obj; expected rgl-bsdf$' export --paint "$paints/solid_blue.json" --format obj --out "$tmp/x.bsdf"
expect_bad "^nacre: --out: $tmp/none/x.bsdf: cannot write: no folder $tmp/none$" export --paint "$paints/solid_blue.json" --out "$tmp/none/x.bsdf"
expect_bad "^nacre: --out: $tmp: is a directory; expected a file$" export --paint "$paints/solid_blue.json" --out "$tmp"
expect_bad '^nacre: --resolution: 3 is not in \[4, 4096\]' export --paint "$paints/solid_blue.json" --out "$tmp/x.bsdf" --resolution 3
expect_bad '^nacre: --resolution: 4096 needs tables of 86016 MiB; at most 2048 MiB$' export --paint "$paints/solid_blue.json" --out "$tmp/x.bsdf" --resolution 4096
expect_bad "^nacre: --grid: '1'; expected 10 or 5$" export --paint "$paints/solid_blue.json" --out "$tmp/x.bsdf" --grid 1
expect_bad '^nacre: --coat-roughness: 0 is not in \[0.005, 1\]' export --paint "$paints/solid_blue.json" --out "$tmp/x.bsdf" --coat-roughness 0
expect_bad '^nacre: --paint is required' export --out "$tmp/x.bsdf"
expect_bad "^nacre: $tmp/none.json: cannot open the file" export --paint "$tmp/none.json" --out "$tmp/x.bsdf"
[[ -e $tmp/x.bsdf ]] && { echo "FAIL: a failed export left $tmp/x.bsdf"; fail=1; }
exit $fail
