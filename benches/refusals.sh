#!/usr/bin/env bash
# How fast hostile or hopeless requests are answered (documented, not run in CI).
#
#   bash benches/refusals.sh
#
# Starts `splinetrack serve` (release build) on 127.0.0.1 and measures, $RUNS times each (median
# and slowest reported):
#   1. a 100-robot fleet on an open 100 m × 100 m hall whose last robot's goal is off the map:
#      the time to its 422 (target ≤ 0.5 s);
#   2. 8 KB PNGs of 2000 × 2000 cells, 1-cell pillars every 2 cells (a million obstacles), every
#      32 cells (3 906 obstacles, within the map's limits but far over its decomposition's budget)
#      and every 48 cells (1 764 obstacles, within both), sent to POST /v1/decompose: the status
#      and the time to the answer (target ≤ 1.5 s);
#   3. 300 requests with made-up HTTP methods: how much /metrics grows (target < 64 KB).
set -euo pipefail
cd "$(dirname "$0")/.."

RUNS="${RUNS:-5}"
PORT="${PORT:-18192}"
. benches/serve.sh

serve "$PORT"

python3 - "$PORT" "$RUNS" <<'PY'
import base64, http.client, json, socket, statistics, struct, sys, time, zlib

port, runs = int(sys.argv[1]), int(sys.argv[2])

def post(path, doc):
    body = json.dumps(doc).encode()
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
    t0 = time.monotonic()
    c.request("POST", path, body, {"content-type": "application/json"})
    r = c.getresponse()
    answer = r.read()
    return r.status, time.monotonic() - t0, len(body), answer

def report(what, path, doc):
    got = [post(path, doc) for _ in range(runs)]
    seconds = sorted(t for _, t, _, _ in got)
    statuses = sorted({s for s, _, _, _ in got})
    print(f"{what}: {got[0][2]} bytes, statuses {statuses}, median {statistics.median(seconds):.3f} s, "
          f"slowest {seconds[-1]:.3f} s")
    return got[0][3]

# 1. a 100-robot fleet, the last goal off the map
robots = [{"id": f"r{i}", "start": [5.0 + 10 * (i % 10), 3.0 + 10 * (i // 10)],
           "goal": [5.0 + 10 * (i % 10), 7.0 + 10 * (i // 10)]} for i in range(100)]
robots[-1]["goal"] = [150.0, 50.0]
fleet = {"map": {"boundary": [[0, 0], [100, 0], [100, 100], [0, 100]]}, "speed": 1.0,
         "parameters": {"clearance": 0.3, "certificate": "tube", "tube_radius": 0.1,
                        "max_speed": 2.0, "disturbance_bound": 0.05},
         "robots": robots}
answer = json.loads(report("100-robot fleet, last goal off the map", "/v1/fleet/plan", fleet))
print("  ", [(e["code"], e["pointer"]) for e in answer["errors"]])

# 2. pillar PNGs
def png(n, spacing):
    rows = b"".join(b"\x00" + bytes(0 if (x % spacing == spacing // 2 and y % spacing == spacing // 2)
                                     else 254 for x in range(n)) for y in range(n))
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", n, n, 8, 0, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(rows, 9)) + chunk(b"IEND", b""))

for spacing in (2, 32, 48):
    image = png(2000, spacing)
    doc = {"map": {"occupancy_grid": {"image": base64.b64encode(image).decode(),
                                      "resolution": 0.05, "origin": [0, 0, 0]}}}
    answer = json.loads(report(f"{len(image)}-byte PNG, pillars every {spacing} cells",
                               "/v1/decompose", doc))
    print("  ", answer.get("detail", "")[:160])

# 3. junk methods
def metrics():
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    c.request("GET", "/metrics")
    return len(c.getresponse().read())

before = metrics()
for i in range(300):
    s = socket.create_connection(("127.0.0.1", port), timeout=5)
    s.sendall(f"JUNK{i:04d}X / HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n".encode())
    while s.recv(65536):
        pass
    s.close()
after = metrics()
print(f"300 made-up methods: /metrics {before} -> {after} bytes (+{after - before})")
PY
