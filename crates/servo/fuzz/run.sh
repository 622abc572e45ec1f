#!/usr/bin/env bash
# Build the AFL++ targets and fuzz each one until it has run EXECS inputs (default 10^7)
# or SECONDS have passed (default 3600), one after another on one core:
#   crates/servo/fuzz/run.sh [EXECS] [SECONDS] [TARGET...]
# Seeds: seeds/<target> here, the motion crate's fixtures (pickle, npy) and the shipped
# robots (robot_profile, robot_urdf). Prints, and appends to target/fuzz-out/summary.tsv,
# executions, execs/s, seconds, crashes, hangs and corpus size per target; crashes and
# hangs are under target/fuzz-out/<target>/out/default.
set -euo pipefail
cd "$(dirname "$0")"
execs=${1:-10000000}
secs=${2:-3600}
shift $(( $# < 2 ? $# : 2 ))
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    targets=(dynamixel_packet feetech_frame state_block bvh pickle npy robot_profile robot_urdf mesh_stl mesh_obj mesh_dae)
fi
cargo afl build --release --quiet
out=target/fuzz-out
mkdir -p "$out"
for t in "${targets[@]}"; do
    in=$out/$t/in
    rm -rf "$in" "$out/$t/out" && mkdir -p "$in"
    case $t in
        pickle) cp ../../motion/tests/fixtures/*.pkl "$in"/ ;;
        npy) cp ../../motion/tests/fixtures/*.npy "$in"/ ;;
        robot_profile) cp ../../../robots/*.toml "$in"/ ;;
        robot_urdf) cp seeds/robot_urdf/* ../../../urdf/*.urdf "$in"/ ;;
        mesh_stl) cp ../../../tests/fixtures/sts18_meshes/meshes/{left_foot.STL,left_forearm.stl} "$in"/ ;;
        mesh_obj) cp ../../../tests/fixtures/sts18_meshes/meshes/torso.obj "$in"/ ;;
        mesh_dae) cp ../../../tests/fixtures/sts18_meshes/meshes/left_thigh.dae "$in"/ ;;
        *) cp seeds/"$t"/* "$in"/ ;;
    esac
    # No UI; no core-dump or CPU-governor checks (a container has neither to set). The
    # targets are persistent-mode binaries reading each input from shared memory (afl
    # 0.18's fuzz!), so afl-fuzz never forks or writes a file per execution.
    AFL_NO_UI=1 AFL_SKIP_CPUFREQ=1 AFL_I_DONT_CARE_ABOUT_MISSING_CRASHES=1 \
        AFL_NO_AFFINITY=1 AFL_SKIP_CRASHES=0 AFL_FAST_CAL=1 \
        cargo afl fuzz -E "$execs" -V "$secs" -i "$in" -o "$out/$t/out" \
        target/release/"$t" > "$out/$t/log" 2>&1 || true
    stats=$out/$t/out/default/fuzzer_stats
    if [ -f "$stats" ]; then
        get() { awk -v k="$1" '$1 == k { print $3 }' "$stats"; }
        printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$t" "$(get execs_done)" "$(get execs_per_sec)" \
            "$(get run_time)" "$(get saved_crashes)" "$(get saved_hangs)" "$(get corpus_count)" \
            >> "$out/summary.tsv"
        echo "$t: $(get execs_done) executions in $(get run_time) s ($(get execs_per_sec)/s), $(get saved_crashes) crashes, $(get saved_hangs) hangs, $(get corpus_count) inputs in the corpus"
    else
        echo "$t: did not run; see $out/$t/log"
    fi
done
