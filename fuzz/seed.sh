#!/usr/bin/env bash
# fuzz/seed.sh: builds the seed corpora in fuzz/seeds/<target>/ (not committed) from the real
# captures in ../shared/data/ (or $ONESITE_TESTDATA), one simulator capture
# (config/sim/small.toml) and the example files under config/. Stream seeds are slices of at
# most 8 KiB, each prefixed with a chunk-plan byte (0: one chunk; 3: three chunk lengths follow).
# The structure-aware targets (scan_decoder, rxp_assembler, nmea_time_model) need no seeds.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$here")
data=${ONESITE_TESTDATA:-$root/../shared/data}
out=$here/seeds
rm -rf "$out"
mkdir -p "$out"
cd "$root"

cap=$(mktemp -d)
trap 'rm -rf "$cap"' EXIT
cargo run -q -p onesite-sim --bin onesite-sim -- capture --scenario config/sim/small.toml -o "$cap" >/dev/null

# slices FILE TARGET NAME: up to 12 slices of 8 KiB spread over FILE (the first at offset 0).
slices() {
    local file=$1 target=$2 name=$3 size n step k
    mkdir -p "$out/$target"
    size=$(stat -c %s "$file")
    n=12
    step=$(( size / n ))
    [ "$step" -lt 8192 ] && step=8192
    for k in $(seq 0 $((n - 1))); do
        local off=$(( k * step ))
        [ "$off" -ge "$size" ] && break
        { printf '\x00'; { tail -c +$((off + 1)) "$file" | head -c 8192 || true; }; } > "$out/$target/$name-$k"
        # The same bytes cut in chunks of 1, 17 and 200 bytes.
        { printf '\x03\x00\x10\xc7'; { tail -c +$((off + 1)) "$file" | head -c 8192 || true; }; } > "$out/$target/$name-$k-chunked"
    done
}

one() { # one FILE TARGET NAME: the whole file (no chunk-plan byte: text targets)
    mkdir -p "$out/$2"
    cp "$1" "$out/$2/$3"
}

slices "$cap/pos.bin" poslv_stream sim
# pos_records reads a file whole: raw slices, no chunk-plan byte (its first byte picks the week).
mkdir -p "$out/pos_records"
for k in 0 1 2 3; do
    { tail -c +$((k * 200000 + 1)) "$cap/pos.bin" | head -c 16000 || true; } > "$out/pos_records/sim-$k"
done
slices "$cap/scan.rxp" rxp_framer sim
slices "$cap/scan.rxp" rxp_reader sim
slices "$cap/nmea.log" nmea_framer sim
if [ -f "$data/rxp/130501_232206_cut.rxp" ]; then
    slices "$data/rxp/130501_232206_cut.rxp" rxp_framer real
    slices "$data/rxp/130501_232206_cut.rxp" rxp_reader real
else
    echo "seed.sh: no real RXP capture under $data (skipped)" >&2
fi
pcap=$data/poslv/clearpath_basic_data_smoke.pcap
if [ -f "$pcap" ] && command -v python3 >/dev/null; then
    # UDP payloads of the classic-libpcap Ethernet capture: one datagram per seed, and the
    # datagrams concatenated as a stream.
    python3 - "$pcap" "$out" <<'PY'
import os, struct, sys
pcap, out = sys.argv[1], sys.argv[2]
b = open(pcap, 'rb').read()
endian = '<' if b[:4] == b'\xd4\xc3\xb2\xa1' else '>'
at, k, stream = 24, 0, bytearray()
os.makedirs(f"{out}/poslv_datagram", exist_ok=True)
while at + 16 <= len(b):
    incl = struct.unpack(endian + 'IIII', b[at:at + 16])[2]
    pkt = b[at + 16:at + 16 + incl]
    at += 16 + incl
    if len(pkt) < 42 or pkt[12:14] != b'\x08\x00':
        continue
    ihl = (pkt[14] & 15) * 4
    payload = pkt[14 + ihl + 8:]
    stream += payload
    if k < 64:
        open(f"{out}/poslv_datagram/real-{k}", 'wb').write(b'\x00' + payload)
    k += 1
os.makedirs(f"{out}/poslv_stream", exist_ok=True)
os.makedirs(f"{out}/pos_records", exist_ok=True)
for j in range(0, min(len(stream), 12 * 8192), 8192):
    open(f"{out}/poslv_stream/real-{j // 8192}", 'wb').write(b'\x00' + stream[j:j + 8192])
    open(f"{out}/pos_records/real-{j // 8192}", 'wb').write(stream[j:j + 16384])
PY
else
    echo "seed.sh: no POS LV capture under $data or no python3 (skipped)" >&2
fi
# Group and message bodies: kind/id bytes then a body (group 1 of the simulator's layout is
# reached by the fuzzer from the id table; seed the sizes).
mkdir -p "$out/poslv_bodies"
for g in 0 1 2 3 4 5 6 7 8; do
    { printf "\\x00\\x$(printf %02x $g)\\x00"; head -c $((60 + 16 * g)) /dev/zero; } > "$out/poslv_bodies/group-$g"
    { printf "\\x01\\x$(printf %02x $g)\\x00"; head -c $((8 + 8 * g)) /dev/zero; } > "$out/poslv_bodies/message-$g"
done
mkdir -p "$out/rxp_packet"
for k in $(seq 0 39); do
    { printf "\\x00\\x$(printf %02x $k)\\x00\\x00"; head -c 64 /dev/zero; } > "$out/rxp_packet/id-$k"
done

mkdir -p "$out/vzctl_server" "$out/vzctl_client"
printf '\x00MEAS_ABORT()\r\nMEAS_BUSY(1)\r\nMEAS_SET_PROG(1)\r\nSCN_SET_RECT_FOV(30,130,0.04,0,360,0.04)\r\nMEAS_START()\r\nMEAS_PROGRESS\r\nINST_IDENT\r\n' > "$out/vzctl_server/daemon"
printf '\x00\xff<OK>\r\n1\r\n<OK>\r\n"VZ-400 S9999222"\r\n<OK>\r\n42.5\r\n<OK>\r\n0\r\n#laser warming up\r\n<OK>\r\n<ERR unknown command FOO>\r\n-0.125,1.5\r\n<OK>\r\n' > "$out/vzctl_client/replies"

one config/onesite.toml file_daemon_config onesite.toml
one config/sites/example-depot.toml file_site example-depot.toml
{ cat config/sites/csv-example/site.toml; printf '\x00'; cat config/sites/csv-example/targets.csv; } > "$out/file_site/csv-example"
mkdir -p "$out/file_station"
{ cat config/survey/station.toml; printf '\x00'; cat config/survey/observations.csv; } > "$out/file_station/example"
{ cat config/survey/two_setups.toml; printf '\x00'; cat config/survey/obs_b.csv; } > "$out/file_station/two_setups"
{ cat "$cap/station.toml"; printf '\x00'; cat "$cap/observations.csv"; } > "$out/file_station/sim"
one config/survey/observations.csv file_observations example.csv
one config/survey/obs_b.csv file_observations obs_b.csv
one "$cap/observations.csv" file_observations sim.csv
for f in "$cap"/*.csv; do
    case $f in *targets*) one "$f" file_targets "sim-$(basename "$f")" ;; esac
done
one config/sites/csv-example/targets.csv file_targets csv-example.csv
one config/survey/grid_obs_a.gsi file_gsi grid_obs_a.gsi
one config/survey/grid_obs_c.gsi file_gsi grid_obs_c.gsi
one config/survey/example_geoid.gtx file_geoid example_geoid.gtx
one config/survey/grid_control.csv file_coordinates grid_control.csv
one config/survey/grid_design.csv file_coordinates grid_design.csv
# The control points with their frame as directives, the geoid the target's own g.gtx.
{ printf '# crs = "EPSG:32633"\n# height = "orthometric"\n# geoid_grid = "g.gtx"\n'; cat config/survey/grid_control.csv; } > "$out/file_coordinates/directives"
# A session folder: the demo's stop record, site file and survey CSV, the start of a fine
# window's recording (its PPS replay) and the end of the POS recording (the record's POS bytes
# rewritten to what is kept).
cargo run -q --release -- demo --speed max -o "$cap/demo" >/dev/null 2>&1
session="$cap/demo/sessions/session"
mkdir -p "$out/file_stop_record"
le32() { printf '\\x%02x\\x%02x\\x%02x\\x%02x' $(($1 & 255)) $(($1 >> 8 & 255)) $(($1 >> 16 & 255)) $(($1 >> 24 & 255)); }
for scan_bytes in 4096 12000; do
    head -c "$scan_bytes" "$session/scan-002.rxp" > "$cap/scan.part"
    n=$(stat -c %s "$cap/scan.part")
    {
        sed "s/^pos_bytes = .*/pos_bytes = [0, 16000]/" "$session/stop-001.toml"
        printf '\x00'
        cat "$session/site.toml"
        printf '\x00'
        cat "$session/targets.csv"
        printf '\x00'
        printf '%b' "$(le32 "$n")"
        cat "$cap/scan.part"
        tail -c 16000 "$session/pos.bin"
    } > "$out/file_stop_record/demo-$scan_bytes"
done
mkdir -p "$out/file_calibration"
cp "$here"/seeds-static/file_calibration/* "$out/file_calibration/"
for d in "$out"/*/; do
    printf '%-22s %4d seeds\n' "$(basename "$d")" "$(ls "$d" | wc -l)"
done
