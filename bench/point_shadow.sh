#!/bin/sh
# The shadow edges of delta lights (render/delta_shadow.h): a square
# occluder translating between a point light (then a spot light) and a
# diffuse floor, 64 x 64 pixels. Per indirect budget sppi (which the
# delta-shadow term shares), prints the time of the boundary terms alone
# (--sppc 0 --sppp 0), their seed-to-seed noise, and the error of the full
# derivative (sppc = sppp = 256) against central finite differences (8192
# spp, eps 0.005); sppi 0 is what a renderer without this term (Mitsuba 3)
# gives. Errors are over 4 x 4-pixel blocks, relative to the FD image's
# block norm: sqrt(sum (A - B)^2 / sum B^2) (as tests/boundary_check.h).
#
# usage: bench/point_shadow.sh [BUILD_DIR]   (default build; needs python3 with numpy)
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
    <film type='hdrfilm'><integer name='width' value='64'/><integer name='height' value='64'/>
      <rfilter type='box'/></film></sensor>
  $1
  <shape type='rectangle' id='quad'><transform name='to_world'><scale value='0.25'/><rotate z='1' angle='20'/>
    <translate x='0.3' z='1.2'/></transform><bsdf type='diffuse'/></shape>
  <shape type='rectangle' id='plane'><transform name='to_world'><scale value='3'/></transform>
    <bsdf type='diffuse'/></shape>
</scene>
EOF
}

# block error of A against B relative to REF's block norm (4 x 4 blocks)
blocks() {
    python3 - "$@" <<'EOF'
import sys, numpy as np
def b(p):
    a = np.load(p).astype(np.float64)
    h, w = a.shape[0] // 4 * 4, a.shape[1] // 4 * 4
    return a[:h, :w].reshape(h // 4, 4, w // 4, 4, -1).sum(axis=(1, 3))
a, c, r = b(sys.argv[1]), b(sys.argv[2]), b(sys.argv[3])
print("%.4f" % np.sqrt(((a - c) ** 2).sum() / (r ** 2).sum()))
EOF
}

scene "<emitter type='point'><point name='position' x='0.6' y='0' z='3'/><rgb name='intensity' value='12'/></emitter>" \
    > "$tmp/point.xml"
scene "<emitter type='spot'><rgb name='intensity' value='12'/><float name='cutoff_angle' value='22'/>
  <float name='beam_width' value='5'/><transform name='to_world'>
  <lookat origin='0.6,0,3' target='0.2,0,0' up='0,1,0'/></transform></emitter>" > "$tmp/spot.xml"

tangent=translate:1,0.3,0
fw() { # $1 scene, $2 sppc, $3 sppp, $4 sppi, $5 seed, $6 output
    "$pn" forward "$1" --param quad.vertex_positions --tangent $tangent --sppc "$2" --sppp "$3" --sppi "$4" \
        --seed "$5" -q -o "$6"
}
for light in point spot; do
    s="$tmp/$light.xml"
    "$pn" fd "$s" --param quad.vertex_positions --tangent $tangent --eps 0.005 --spp 8192 --seed 9 \
        -q -o "$tmp/fd.npy"
    echo "$light light, 64 x 64: boundary terms alone (time, seed-to-seed noise) and C + P + B against FD"
    for sppi in 0 16 64 256; do
        if [ "$sppi" -gt 0 ]; then
            t0=$(date +%s.%N)
            fw "$s" 0 0 "$sppi" 5 "$tmp/b5.npy"
            t1=$(date +%s.%N)
            fw "$s" 0 0 "$sppi" 6 "$tmp/b6.npy"
            tb=$(echo "$t1 - $t0" | bc)
            nb=$(blocks "$tmp/b5.npy" "$tmp/b6.npy" "$tmp/fd.npy")
        else
            tb=0
            nb=-
        fi
        fw "$s" 256 256 "$sppi" 5 "$tmp/full.npy"
        err=$(blocks "$tmp/full.npy" "$tmp/fd.npy" "$tmp/fd.npy")
        printf '  sppi %4d  B alone %6.2f s, noise %s   C+P+B vs FD %s\n' "$sppi" "$tb" "$nb" "$err"
    done
done
