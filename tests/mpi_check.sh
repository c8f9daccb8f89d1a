#!/bin/sh
# Renders over MPI against one process (registered by tests/CMakeLists.txt
# when CMake finds MPI): `mpirun -n 2` and `-n 3` of render, fd, forward and
# backward on tests/data/mpi/shadow.xml give the single-process result, and a
# rank that fails ends every rank with its message.
#   usage: mpi_check.sh MPIEXEC PENUMBRA DATA_DIR
# Expectations (include/penumbra/penumbra.h, pn_comm):
# - render, fd and the continuous term of forward deal film tiles to the
#   ranks and merge the gathered blocks in tile order as one process does:
#   the files must be byte-identical (cmp);
# - the boundary terms and backward deal sample slices to the ranks, each
#   summing its slices in double precision, and add the ranks' totals in rank
#   order: the grouping of a double sum differs from one process's, so a
#   float may round differently (by 1 in 2^24 of its value). We require
#   rel = sum|A - B| / sum|B| <= 1e-6 (and print whether the files are
#   identical, as they were when this test was written): one slice of the 32
#   lost or counted twice changes the result by about 3%, far above that.
set -u
MPIEXEC=$1
PN=$2
DATA=$3
SCENE=$DATA/mpi/shadow.xml
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
cd "$T" || exit 1
# root in CI's fresh machine; more ranks than cores on a small one
# (OpenMPI leaves its own allocations at exit: no leak report for the ranks
# of a sanitizer build; test_comm covers the library's group without MPI)
RUN="$MPIEXEC --oversubscribe --allow-run-as-root -x ASAN_OPTIONS=detect_leaks=0"
failed=0
passed=0
check() { # name, condition result (0 ok)
  if [ "$2" -eq 0 ]; then passed=$((passed + 1)); echo "ok: $1"; else failed=$((failed + 1)); echo "FAILED: $1"; fi
}
same_files() { # a b: byte-identical
  cmp -s "$1" "$2"
}
within_rounding() { # a b: rel <= 1e-6, and sum|b| > 0 (a result of zeros would pass trivially)
  line=$("$PN" compare "$1" "$2" | tail -n 1) || return 1
  rel=$(echo "$line" | sed -n 's/.*rel=\([^ ]*\).*/\1/p')
  if cmp -s "$1" "$2"; then echo "  $1 = $2 (identical)"; else echo "  $1 vs $2: $line"; fi
  awk -v r="$rel" 'BEGIN { exit !(r <= 1e-6) }'
}
nonzero() { # a result that is not all zeros (zero: the same with every term off)
  line=$("$PN" compare "$1" "$2" | tail -n 1)
  mae=$(echo "$line" | sed -n 's/.*mae=\([^ ]*\).*/\1/p')
  awk -v m="$mae" 'BEGIN { exit !(m > 0) }'
}
FWD="--param ball.vertex_positions --tangent translate:1,0,0"
# one process (no launcher: the command does not start MPI at all)
"$PN" render "$SCENE" -Dspp=16 -o r1.pfm -q --threads 1 || exit 1
"$PN" fd "$SCENE" $FWD --eps 0.01 -o fd1.pfm -q --threads 1 || exit 1
"$PN" forward "$SCENE" $FWD --spp 16 -o f1.pfm -q --threads 1 || exit 1
"$PN" forward "$SCENE" $FWD --spp 16 --sppp 0 --sppi 0 -o c1.pfm -q --threads 1 || exit 1
"$PN" forward "$SCENE" $FWD --sppc 0 --sppp 0 --sppi 0 -o zero.pfm -q --threads 1 || exit 1
"$PN" backward "$SCENE" --loss l2 --target r1.pfm --spp 8 -Dspp=8 --param ball.vertex_positions \
  --param floor.reflectance.value --param emitter_0.radiance.value -o b1 -q --threads 1 > /dev/null || exit 1
"$PN" backward "$SCENE" --loss l2 --target r1.pfm --sppc 0 --sppp 0 --sppi 0 --param ball.vertex_positions \
  -o b0 -q --threads 1 > /dev/null || exit 1
nonzero f1.pfm zero.pfm; check "the single-process derivative image is not all zeros" $?
nonzero b1/ball.vertex_positions.npy b0/ball.vertex_positions.npy; check "the single-process gradient is not all zeros" $?
for n in 1 2 3; do
  $RUN -n $n "$PN" render "$SCENE" -Dspp=16 -o r$n.mpi.pfm -q --threads 1
  check "render, $n ranks: exit status 0" $?
  same_files r1.pfm r$n.mpi.pfm; check "render, $n ranks: identical to one process" $?
  $RUN -n $n "$PN" fd "$SCENE" $FWD --eps 0.01 -o fd$n.mpi.pfm -q --threads 1
  same_files fd1.pfm fd$n.mpi.pfm; check "fd, $n ranks: identical to one process" $?
  $RUN -n $n "$PN" forward "$SCENE" $FWD --spp 16 --sppp 0 --sppi 0 -o c$n.mpi.pfm -q --threads 1
  same_files c1.pfm c$n.mpi.pfm; check "forward (continuous term), $n ranks: identical to one process" $?
  $RUN -n $n "$PN" forward "$SCENE" $FWD --spp 16 -o f$n.mpi.pfm -q --threads 1
  within_rounding f$n.mpi.pfm f1.pfm; check "forward (all terms, octree guide), $n ranks: one process's to float rounding" $?
  $RUN -n $n "$PN" backward "$SCENE" --loss l2 --target r1.pfm --spp 8 -Dspp=8 --param ball.vertex_positions \
    --param floor.reflectance.value --param emitter_0.radiance.value -o b$n.mpi -q --threads 1 > /dev/null
  check "backward, $n ranks: exit status 0" $?
  for g in ball.vertex_positions floor.reflectance.value emitter_0.radiance.value; do
    within_rounding b$n.mpi/$g.npy b1/$g.npy; check "backward $g, $n ranks: one process's to float rounding" $?
  done
done
# a rank that fails (its scene file is malformed) ends every rank, with its
# message, while rank 0 waits for it in the render's first collective
printf '<scene version="3.0.0">\n<shape type="sphere">\n</scene>\n' > bad.xml
timeout 120 $RUN -n 2 sh -c 'S=$1; [ "$OMPI_COMM_WORLD_RANK" = 1 ] && S=bad.xml; exec "$0" render "$S" -o x.pfm -q' \
  "$PN" "$SCENE" > fail.out 2>&1
rc=$?
cat fail.out
[ $rc -ne 0 ] && [ $rc -ne 124 ]; check "a failing rank: non-zero exit status, no hang (got $rc)" $?
grep -q 'rank 1 of 2).*bad.xml:3:3: malformed XML' fail.out; check "a failing rank: its message is printed" $?
[ ! -e x.pfm ]; check "a failing rank: no output written" $?
# ranks that disagree (another sample count on rank 1) all stop with a message
timeout 120 $RUN -n 2 sh -c 'X=4; [ "$OMPI_COMM_WORLD_RANK" = 1 ] && X=5; exec "$0" render "$1" -Dspp=$X -o y.pfm -q' \
  "$PN" "$SCENE" > disagree.out 2>&1
rc=$?
[ $rc -ne 0 ] && [ $rc -ne 124 ]; check "ranks that disagree: non-zero exit status, no hang (got $rc)" $?
grep -q 'do not agree on the scene and options' disagree.out; check "ranks that disagree: the message is printed" $?
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
