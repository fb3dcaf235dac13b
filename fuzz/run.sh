#!/usr/bin/env bash
# Reruns the fuzz targets on their corpora (fuzz/README.md).
#
#   fuzz/run.sh                      # a short run of every target (RUNS=100000 each)
#   RUNS=10000000 fuzz/run.sh        # the full run
#   fuzz/run.sh bvh_parse            # one target
#   MINIMIZE=1 fuzz/run.sh           # afterwards, shrink each corpus back to a minimal set
#
# New inputs go to fuzz/corpus/<target>/, crashes to fuzz/artifacts/<target>/. Needs
# `cargo install cargo-fuzz` and a nightly toolchain. One worker per target, one rayon thread.
set -euo pipefail
cd "$(dirname "$0")"

RUNS="${RUNS:-100000}"
# A few real clips of 22 joints take about 10 KB; leave room above that.
MAX_LEN="${MAX_LEN:-32768}"
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(bvh_parse database_load gltf_parse)
export RAYON_NUM_THREADS="${RAYON_NUM_THREADS:-1}"

for target in "${targets[@]}"; do
    extra=()
    [ "$target" = bvh_parse ] && extra+=(-dict=bvh.dict)
    [ "$target" = gltf_parse ] && extra+=(-dict=gltf.dict)
    mkdir -p "corpus/$target" "artifacts/$target"
    echo "== $target: $RUNS runs"
    cargo +nightly fuzz run "$target" "corpus/$target" -- \
        -runs="$RUNS" -max_len="$MAX_LEN" -timeout=1 -rss_limit_mb=2048 -malloc_limit_mb=512 \
        -print_final_stats=1 "${extra[@]}" 2>&1 | grep -v '^"' | cut -c1-400 | tail -n 40
    if [ "${MINIMIZE:-0}" = 1 ]; then
        # Keep the named seeds (names with a dot), then add only the inputs that reach new
        # edges (hit counts ignored: that keeps the corpus at a few hundred files).
        host="$(rustc -vV | sed -n 's/^host: //p')"
        fresh="$(mktemp -d)"
        find "corpus/$target" -type f -name '*.*' -exec cp {} "$fresh" \;
        "target/$host/release/$target" -set_cover_merge=1 -use_counters=0 -max_len="$MAX_LEN" \
            -timeout=1 -rss_limit_mb=2048 "$fresh" "corpus/$target" 2>&1 | tail -n 1
        rm -rf "corpus/$target" && mv "$fresh" "corpus/$target" && chmod 755 "corpus/$target"
        echo "corpus/$target: $(find "corpus/$target" -type f | wc -l) files, $(du -sb "corpus/$target" | cut -f1) bytes"
    fi
done
