#!/usr/bin/env bash
# Dense panorama against coarse panorama + fine windows, on the simulators' truth.
#
#   benches/stop_procedures.sh [SEEDS] [PANORAMA_SEEDS]
#
# For each site (config/sim/exact.toml: the default site; config/sim/exact-far.toml: targets
# at 12-26 m; both with an exact POS at the stop and an exact survey, so the residuals and the
# parameter errors are the target extraction's own) and each procedure, runs `onesite demo` over
# seeds 1..SEEDS (default 20; the panorama over 1..PANORAMA_SEEDS, default 5, as it takes
# several times longer) and prints per run the stop's scanning time (simulated s), the target
# centres against the truth (RMS and largest, mm), the residual RMS (mm) and the lever-arm (mm)
# and rotation (deg) errors, then the worst over the seeds.
set -euo pipefail
seeds=${1:-20}
pano_seeds=${2:-5}
cd "$(dirname "$0")/.."
cargo build --release --quiet
bin=target/release/onesite
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
printf '%-10s %-11s %4s %8s %8s %8s %8s %9s %9s\n' site procedure seed stop_s ext_rms ext_max res_rms lever_mm rot_deg
for site in exact exact-far; do
  for procedure in coarse-fine panorama; do
    n=$seeds
    [ "$procedure" = panorama ] && n=$pano_seeds
    worst="0 0 0 0 0 0"
    for seed in $(seq 1 "$n"); do
      log="$out/$site-$procedure-$seed.log"
      if ! "$bin" demo --scenario "config/sim/$site.toml" --seed "$seed" --procedure "$procedure" \
          --speed 8 -o "$out/run" >"$log" 2>&1; then
        printf '%-10s %-11s %4s  failed: %s\n' "$site" "$procedure" "$seed" "$(grep -m1 'refused\|abandoned\|no calibration' "$log" || tail -1 "$log")"
        continue
      fi
      row=$(awk '
        /^stop scanning time:/ { stop = $4 }
        /^target centres against the truth:/ { rms = $7; max = $10 }
        /^error: lever arm/ { lever = $4; rot = $7; res = $11 }
        END { printf "%s %s %s %s %s %s", stop, rms, max, res, lever, rot }' "$log")
      read -r stop rms max res lever rot <<<"$row"
      printf '%-10s %-11s %4s %8s %8s %8s %8s %9s %9s\n' "$site" "$procedure" "$seed" "$stop" "$rms" "$max" "$res" "$lever" "$rot"
      worst=$(awk -v w="$worst" -v r="$row" 'BEGIN { split(w, a); split(r, b); for (i = 1; i <= 6; i++) { v = b[i] + 0; if (v > a[i]) a[i] = v }; printf "%s %s %s %s %s %s", a[1], a[2], a[3], a[4], a[5], a[6] }')
    done
    read -r stop rms max res lever rot <<<"$worst"
    printf '%-10s %-11s %4s %8s %8s %8s %8s %9s %9s\n' "$site" "$procedure" worst "$stop" "$rms" "$max" "$res" "$lever" "$rot"
  done
done
