#!/usr/bin/env bash
# Peak memory under concurrent large grids (documented, not run in CI).
#
#   bash benches/memory.sh
#
# Starts `splinetrack serve` (release build) on 127.0.0.1 and sends $CONCURRENT (default 20)
# POST /v1/decompose at once, each a 5.6 MB document: a 2048 × 2048 PGM occupancy grid (a hall
# with ten racks) in base64. Prints the statuses, the slowest answer, and the server's resident
# memory (from /proc) before, at its peak (VmHWM) and 3 s after. Target: all 200, peak ≤ 400 MB.
set -euo pipefail
cd "$(dirname "$0")/.."

CONCURRENT="${CONCURRENT:-20}"
PORT="${PORT:-18193}"
. benches/serve.sh

serve "$PORT"

python3 - "$PORT" "$CONCURRENT" "$SERVER" <<'PY'
import base64, collections, http.client, json, sys, threading, time

port, concurrent, pid = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]

def memory(field):
    for line in open(f"/proc/{pid}/status"):
        if line.startswith(field + ":"):
            return int(line.split()[1]) / 1024  # MiB
    return float("nan")

n = 2048
pixels = bytearray([254]) * (n * n)
for y in range(n):
    for x in (0, 1, n - 2, n - 1):
        pixels[y * n + x] = 0
for x in range(n):
    for y in (0, 1, n - 2, n - 1):
        pixels[y * n + x] = 0
for k in range(10):
    for y in range(150 + k * 185, 190 + k * 185):
        pixels[y * n + 200:y * n + 1850] = bytes(1650)
image = f"P5\n{n} {n}\n255\n".encode() + bytes(pixels)
body = json.dumps({"map": {"occupancy_grid": {"image": base64.b64encode(image).decode(),
                                              "resolution": 0.05, "origin": [0, 0, 0]}}}).encode()

idle = memory("VmRSS")
statuses, times = collections.Counter(), []
def one():
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=120)
    t0 = time.monotonic()
    c.request("POST", "/v1/decompose", body, {"content-type": "application/json"})
    r = c.getresponse()
    r.read()
    times.append(time.monotonic() - t0)
    statuses[r.status] += 1

threads = [threading.Thread(target=one) for _ in range(concurrent)]
for t in threads:
    t.start()
for t in threads:
    t.join()
peak, after = memory("VmHWM"), memory("VmRSS")
time.sleep(3)
print(f"{concurrent} concurrent {len(body) / 1e6:.1f} MB grids: statuses {dict(statuses)}, "
      f"slowest {max(times):.2f} s; RSS idle {idle:.0f} MiB, peak {peak:.0f} MiB, "
      f"3 s after {memory('VmRSS'):.0f} MiB")
PY
