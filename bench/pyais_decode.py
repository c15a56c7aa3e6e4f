#!/usr/bin/env python3
"""Decode an NMEA file with pyais (from memory, like `seaway ais bench`) and print the rate.

pyais's IterMessages frames lines, checks checksums, reassembles fragments and skips lines it
cannot parse (the $PGHP time tags); each message is then decoded in full with .decode(). The
rate counts VDM/VDO sentences, the same unit seaway reports.
"""
import json
import sys
import time

import pyais
from pyais.stream import IterMessages


def main(path, min_seconds):
    data = open(path, "rb").read()
    lines = [l for l in data.split(b"\n") if l]
    sentences = sum(1 for l in lines if l[3:6] in (b"VDM", b"VDO"))
    passes = 0
    messages = 0
    t0 = time.perf_counter()
    while True:
        messages = 0
        for msg in IterMessages(lines):
            try:
                msg.decode()
                messages += 1
            except Exception:
                pass
        passes += 1
        if time.perf_counter() - t0 >= min_seconds:
            break
    dt = time.perf_counter() - t0
    print(json.dumps({
        "decoder": f"pyais {pyais.__version__}",
        "python": sys.version.split()[0],
        "file_bytes": len(data),
        "sentences": sentences,
        "messages": messages,
        "passes": passes,
        "seconds": dt,
        "sentences_per_s": sentences * passes / dt,
        "messages_per_s": messages * passes / dt,
    }))


if __name__ == "__main__":
    main(sys.argv[1], float(sys.argv[2]) if len(sys.argv) > 2 else 3.0)
