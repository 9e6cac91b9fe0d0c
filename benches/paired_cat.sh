#!/usr/bin/env bash
# benches/paired_cat.sh ROUNDS PREV NEW DIR...: paired timings of RXP decoding against `cat`
# (issue 15, BENCHMARKS.md). DIR is a capture (`onesite-sim capture ... -o DIR`: scan.rxp,
# pos.bin, targets_ecef.csv); PREV and NEW are two `onesite` binaries. Each round runs, per
# DIR: `cat scan.rxp | wc -c`, then `decode rxp --summary` and `calibrate` with PREV and NEW in
# turn. Prints the median wall and CPU (user + sys) seconds of each, and NEW / cat.
set -euo pipefail
rounds=${1:?usage: benches/paired_cat.sh ROUNDS PREV NEW DIR...}
prev=$2
new=$3
shift 3
times=$(mktemp)
trap 'rm -f "$times" "$times".toml' EXIT
run() { # label command...
    local label=$1
    shift
    /usr/bin/time -a -o "$times" -f "$label %e %U %S" "$@" >/dev/null 2>&1
}
for _ in $(seq "$rounds"); do
    for dir in "$@"; do
        run "$dir cat" bash -c "cat '$dir/scan.rxp' | wc -c"
        for which in prev new; do
            bin=$prev
            [ "$which" = new ] && bin=$new
            run "$dir $which-decode" "$bin" decode rxp --summary "$dir/scan.rxp"
            run "$dir $which-calibrate" "$bin" calibrate --scene "$dir/scan.rxp" \
                --pos "$dir/pos.bin" --targets "$dir/targets_ecef.csv" -o "$times.toml" \
                --created 2026-01-01T00:00:00Z
        done
    done
done
sort -k1,2 -s "$times" | awk '
    function median(a, n,   i, j, t) {
        for (i = 2; i <= n; i++) for (j = i; j > 1 && a[j-1] > a[j]; j--) { t = a[j]; a[j] = a[j-1]; a[j-1] = t }
        return n % 2 ? a[(n+1)/2] : (a[n/2] + a[n/2+1]) / 2
    }
    function flush() {
        if (key == "") return
        w = median(wall, n); c = median(cpu, n)
        if (name == "cat") catw[dir] = w
        ratio = (name != "cat" && catw[dir] > 0) ? sprintf("  %.1fx of cat", w / catw[dir]) : ""
        printf "%-40s wall %.3f s  cpu %.3f s%s\n", key, w, c, ratio
    }
    { k = $1 " " $2; if (k != key) { flush(); key = k; dir = $1; name = $2; n = 0 }
      n++; wall[n] = $3; cpu[n] = $4 + $5 }
    END { flush() }'
