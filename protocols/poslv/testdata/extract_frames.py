#!/usr/bin/env python3
"""Copies single frames out of the real POS LV V5 capture into golden .bin files.

Usage: extract_frames.py PCAP OUTDIR

Reads the classic-libpcap Ethernet/IPv4/UDP capture, splits each datagram into frames by the
byte count, and writes the LAST frame of each wanted (kind, id) as `<kind>_<id>.bin`. Prints
each frame's fields (struct unpacking straight from the reference tables) so the values in
`tests/golden.rs` can be checked against an implementation nobody on the project wrote.
"""
import struct
import sys

WANTED = {(b"$GRP", i) for i in (1, 2, 3, 4, 7, 10, 99, 20000)} | {
    (b"$MSG", i) for i in (20, 50, 52, 61)
}

def frames(pcap):
    off = 24
    while off < len(pcap):
        _, _, incl, _ = struct.unpack_from("<IIII", pcap, off)
        off += 16
        pkt = pcap[off:off + incl]
        off += incl
        ihl = (pkt[14] & 15) * 4
        udp = pkt[14 + ihl:]
        payload = udp[8:struct.unpack_from(">H", udp, 4)[0]]
        i = 0
        while i < len(payload):
            ident, count = struct.unpack_from("<HH", payload, i + 4)
            yield payload[i:i + count + 8]
            i += count + 8

def main():
    pcap = open(sys.argv[1], "rb").read()
    last = {}
    for f in frames(pcap):
        key = (f[:4], struct.unpack_from("<H", f, 4)[0])
        if key in WANTED:
            last[key] = f
    for (tok, ident), f in sorted(last.items()):
        name = "%s_%d.bin" % ("group" if tok == b"$GRP" else "message", ident)
        open("%s/%s" % (sys.argv[2], name), "wb").write(f)
        assert sum(struct.unpack("<%dH" % (len(f) // 2), f)) & 0xFFFF == 0
        print(name, len(f))
        if tok == b"$GRP":
            print("  td", repr(struct.unpack_from("<dddBB", f, 8)))
        else:
            print("  transaction", struct.unpack_from("<H", f, 8)[0])
        if (tok, ident) == (b"$GRP", 1):
            print("  ", repr(struct.unpack_from("<dddfffddddffffffffB", f, 34)))
        if (tok, ident) == (b"$GRP", 2):
            print("  ", repr(struct.unpack_from("<12f", f, 34)))
        if (tok, ident) == (b"$GRP", 3):
            st, n, cb = struct.unpack_from("<bBH", f, 34)
            print("  ", st, n, cb)
            k = 38
            for c in range(cb // 20):
                print("   ch", repr(struct.unpack_from("<HHffff", f, k)))
                k += 20
            print("  ", repr(struct.unpack_from("<fffHIdffHI", f, k)))
        if (tok, ident) == (b"$GRP", 4):
            print("  ", repr(struct.unpack_from("<6iBBBH", f, 34)))
        if (tok, ident) == (b"$GRP", 7):
            print("  ", repr(struct.unpack_from("<IB", f, 34)))
        if (tok, ident) == (b"$GRP", 10):
            print("  ", ["%#x" % v for v in struct.unpack_from("<IIIIHHHHHI", f, 34)])
        if (tok, ident) == (b"$GRP", 99):
            print("  ", repr(f[34:154].rstrip(b"\0")), repr(f[154:234].rstrip(b"\0")),
                  repr(f[234:314].rstrip(b"\0")), repr(struct.unpack_from("<fIfff", f, 314)))
        if (tok, ident) == (b"$MSG", 20):
            print("  ", repr(struct.unpack_from("<BBB18fB", f, 10)))
        if (tok, ident) in ((b"$MSG", 52), (b"$MSG", 61)):
            n = struct.unpack_from("<H", f, 10)[0]
            print("  ", n, struct.unpack_from("<%dHH" % n, f, 12))
        if (tok, ident) == (b"$MSG", 50):
            print("  ", f[10])

main()
