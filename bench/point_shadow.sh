#!/bin/sh
# The shadow edges of delta lights (render/delta_shadow.h): a square
# occluder translating between a point light (then a spot light) and a
# diffuse floor, 128 x 128 pixels. Prints, per indirect budget (which the
# delta-shadow term shares), the forward render's time and its error against
# central finite differences (penumbra compare: rel = sum|A - B| / sum|B|),
# and the error with the indirect budget off (what a renderer without this
# term, such as Mitsuba 3, gives: its continuous and primary terms only).
#
# usage: bench/point_shadow.sh [BUILD_DIR]   (default build)
set -eu
build=${1:-build}
pn="$build/penumbra"
[ -x "$pn" ] || { echo "point_shadow.sh: no $pn (build first)" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

scene() { # $1: the emitter element
    cat <<EOF
<scene version='3.0.0'>
  <integrator type='path'><integer name='max_depth' value='2'/></integrator>
  <sensor type='perspective'><float name='fov' value='30'/>
    <transform name='to_world'><lookat origin='0,-0.01,4' target='0,0,0' up='0,1,0'/></transform>
    <film type='hdrfilm'><integer name='width' value='128'/><integer name='height' value='128'/>
      <rfilter type='box'/></film></sensor>
  $1
  <shape type='rectangle' id='quad'><transform name='to_world'><scale value='0.25'/><rotate z='1' angle='20'/>
    <translate x='0.3' z='1.2'/></transform><bsdf type='diffuse'/></shape>
  <shape type='rectangle' id='plane'><transform name='to_world'><scale value='3'/></transform>
    <bsdf type='diffuse'/></shape>
</scene>
EOF
}

scene "<emitter type='point'><point name='position' x='0.6' y='0' z='3'/><rgb name='intensity' value='12'/></emitter>" \
    > "$tmp/point.xml"
scene "<emitter type='spot'><rgb name='intensity' value='12'/><float name='cutoff_angle' value='22'/>
  <float name='beam_width' value='5'/><transform name='to_world'>
  <lookat origin='0.6,0,3' target='0.2,0,0' up='0,1,0'/></transform></emitter>" > "$tmp/spot.xml"

tangent=translate:1,0.3,0
for light in point spot; do
    s="$tmp/$light.xml"
    "$pn" fd "$s" --param quad.vertex_positions --tangent $tangent --eps 0.005 --spp 8192 --seed 9 \
        -q -o "$tmp/fd.exr"
    echo "$light light: forward (sppc = sppp = 64) against FD (8192 spp, eps 0.005)"
    for sppi in 0 16 64 256; do
        t0=$(date +%s.%N)
        "$pn" forward "$s" --param quad.vertex_positions --tangent $tangent --sppc 64 --sppp 64 --sppi $sppi \
            --seed 5 -q -o "$tmp/fw.exr"
        t1=$(date +%s.%N)
        line=$("$pn" compare "$tmp/fw.exr" "$tmp/fd.exr" | tail -n 1)
        printf '  sppi %4d  %6.2f s  %s\n' "$sppi" "$(echo "$t1 - $t0" | bc)" "$line"
    done
done
