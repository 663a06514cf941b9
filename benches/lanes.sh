#!/usr/bin/env bash
# Cheap requests while heavy ones run (documented, not run in CI).
#
#   bash benches/lanes.sh
#
# Starts `splinetrack serve` (release build) on 127.0.0.1 twice, once with `--reserve-workers 0`
# (the baseline: heavy work may hold every thread) and once with the default reserve of one
# thread, and in each for $DURATION seconds:
#   - $HEAVY clients loop on heavy valid fleets: $ROBOTS robots (default 32) on the map of
#     examples/fleet-warehouse.json, their starts and goals drawn (seeded) from its aisles, each
#     request a new fleet (its robots' ids suffixed with a counter: the answer is not cached, and
#     the fleet is planned again, about a second of one core each);
#   - one client loops on ordinary two-cell scenarios: examples/two-cells.json, each a new one
#     (its durations scaled likewise), so every request solves two cells.
# It prints, per run, the two-cell requests' count, statuses, median, p95 and slowest latency,
# and the fleets' count and statuses. Target: with the reserve, the two-cell p95 ≤ 1 s, all 200.
set -euo pipefail
cd "$(dirname "$0")/.."

DURATION="${DURATION:-30}"
HEAVY="${HEAVY:-4}"
ROBOTS="${ROBOTS:-32}"
PORT="${PORT:-18191}"
. benches/serve.sh


for reserve in 0 1; do
  serve "$PORT" --reserve-workers "$reserve"
  python3 - "http://127.0.0.1:$PORT" "$DURATION" "$HEAVY" "$reserve" "$ROBOTS" <<'PY'
import copy, http.client, json, random, statistics, sys, threading, time, urllib.parse

base, duration, heavy, reserve = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
robots = int(sys.argv[5])
url = urllib.parse.urlparse(base)

fleet = json.load(open("examples/fleet-warehouse.json"))

def spots(n, rng):
    """n points of the warehouse's free space, away from racks, walls and each other."""
    margin = fleet["parameters"]["clearance"] + fleet["parameters"]["tube_radius"] + 0.3
    racks = [(min(x for x, _ in h), min(y for _, y in h), max(x for x, _ in h), max(y for _, y in h))
             for h in fleet["map"]["holes"]]
    out = []
    while len(out) < n:
        p = (rng.uniform(margin, 50 - margin), rng.uniform(margin, 24 - margin))
        if any(x0 - margin < p[0] < x1 + margin and y0 - margin < p[1] < y1 + margin
               for x0, y0, x1, y1 in racks):
            continue
        if any((p[0] - q[0]) ** 2 + (p[1] - q[1]) ** 2 < (2 * margin + 0.5) ** 2 for q in out):
            continue
        out.append(p)
    return out

rng = random.Random(1)
starts, goals = spots(robots, rng), spots(robots, rng)
fleet["robots"] = [{"id": f"r{i}", "start": list(s), "goal": list(g)}
                   for i, (s, g) in enumerate(zip(starts, goals))]
# robots whose start or goal the service refuses (too close to a wall for its cells) are left out
for _ in range(10):
    c = http.client.HTTPConnection(url.hostname, url.port, timeout=120)
    c.request("POST", "/v1/fleet/plan", json.dumps(fleet).encode(), {"content-type": "application/json"})
    r = c.getresponse()
    answer = json.loads(r.read())
    if r.status == 200:
        break
    bad = {int(e["pointer"].split("/")[2]) for e in answer.get("errors", [])
           if e["pointer"].startswith("/robots/")}
    if r.status != 422 or not bad:
        sys.exit(f"the fleet is refused: {r.status} {answer}")
    fleet["robots"] = [x for i, x in enumerate(fleet["robots"]) if i not in bad]
else:
    sys.exit("no valid fleet")
cells = json.load(open("examples/two-cells.json"))
counter = iter(range(1, 10**9))
lock = threading.Lock()
stop_at = time.monotonic() + duration

def post(conn, path, doc):
    body = json.dumps(doc).encode()
    t0 = time.monotonic()
    conn.request("POST", path, body, {"content-type": "application/json"})
    r = conn.getresponse()
    r.read()
    return r.status, time.monotonic() - t0

def loop(path, make, out):
    conn = http.client.HTTPConnection(url.hostname, url.port, timeout=120)
    while time.monotonic() < stop_at:
        with lock:
            n = next(counter)
        status, seconds = post(conn, path, make(n))
        out.append((status, seconds))

def new_fleet(n):
    d = copy.deepcopy(fleet)
    for r in d["robots"]:
        r["id"] = f"{r['id']}-{n}"
    return d

def new_cells(n):
    d = copy.deepcopy(cells)
    for s in d["segments"]:
        s["duration"] = s["duration"] * (1 + n * 1e-6)
    return d

heavy_out, cheap_out = [], []
threads = [threading.Thread(target=loop, args=("/v1/fleet/plan", new_fleet, heavy_out))
           for _ in range(heavy)]
for t in threads:
    t.start()
time.sleep(1.0)  # the fleets hold the workers first
cheap = threading.Thread(target=loop, args=("/v1/scenarios", new_cells, cheap_out))
cheap.start()
for t in threads + [cheap]:
    t.join()

def statuses(out):
    counts = {}
    for s, _ in out:
        counts[s] = counts.get(s, 0) + 1
    return " ".join(f"{k}:{v}" for k, v in sorted(counts.items()))

lat = sorted(s for _, s in cheap_out)
p95 = lat[max(0, int(round(0.95 * len(lat))) - 1)]
print(f"reserve {reserve}: two-cell scenarios: {len(lat)} requests ({statuses(cheap_out)}), "
      f"median {statistics.median(lat) * 1e3:.1f} ms, p95 {p95 * 1e3:.1f} ms, "
      f"slowest {lat[-1] * 1e3:.1f} ms; fleets of {len(fleet['robots'])} robots: "
      f"{len(heavy_out)} ({statuses(heavy_out)}), "
      f"median {statistics.median(s for _, s in heavy_out):.2f} s")
PY
  stop_server
done
