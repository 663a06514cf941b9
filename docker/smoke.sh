#!/usr/bin/env bash
# Smoke test of the container image, the compose file and the Kubernetes example, without a
# registry or a Docker engine: podman (with runc, cgroupfs) as root.
#
#   bash docker/smoke.sh        # CI runs it (.ci/run); a few minutes the first time, then < 1 min
#
# 1. deploy/kubernetes/*.yaml against the Kubernetes JSON schemas (kubernetes-validate, offline),
#    the drain/grace/stop periods of those manifests and of docker/compose.yaml, and their memory
#    limits against the service's own budgets under their environments. Always runs.
# 2. When the machine can run containers (root, podman, runc, debootstrap, installed from Debian
#    when missing): the base image (docker/base-image.sh), the release binary, the runtime image
#    localhost/splinetrack:latest (docker/Dockerfile, target runtime-prebuilt) and its size; a
#    container on 127.0.0.1 with a read-only root file system: time to healthy by the image's own
#    HEALTHCHECK, a scenario and a plan, the user 10001, the read-only root, and SIGTERM during a
#    slow request (sent before the signal, it completes with 200 after it; /readyz is 503 during
#    the drain; after the drain a new connection is refused; exit status 0).
# 3. docker/compose.yaml with podman-compose: config, up (Redis, two replicas, nginx), healthy, a
#    scenario POSTed on one replica fetched on the other and through the front, down.
# When containers cannot run here it says why and skips 2 and 3 (exit 0). Every check prints a
# PASS or FAIL line; the exit status is non-zero when one failed. Containers it started are
# removed; the images stay (for the next run's speed).
#
# Environment: SPLINETRACK (a built binary; default: cargo build --release and
# target/release/splinetrack), HEALTHY_TARGET_S (default 2), SMOKE_TIMEOUT_S (default 3600: the
# whole script, a first run's debootstrap and release build included).
set -euo pipefail
cd "$(dirname "$0")/.."

# The watchdog: the script runs under timeout(1), which signals its whole process group (podman,
# curl, pip...) when the time is up; the EXIT trap cleans up, and this outer shell says so. Every
# timeout inside is --foreground, so that it stays in that group (a plain timeout makes a group of
# its own, which the watchdog's signal would not reach).
SMOKE_TIMEOUT_S=${SMOKE_TIMEOUT_S:-3600}
if [[ -z "${SMOKE_WATCHED:-}" ]]; then
  rc=0
  SMOKE_WATCHED=1 timeout --kill-after=60 "$SMOKE_TIMEOUT_S" bash docker/smoke.sh "$@" || rc=$?
  if [[ $rc -ne 0 && $SECONDS -ge $SMOKE_TIMEOUT_S ]]; then
    echo "FAIL smoke: stopped by its watchdog after $SECONDS s (SMOKE_TIMEOUT_S=$SMOKE_TIMEOUT_S)"
  fi
  exit $rc
fi

KUBERNETES_VALIDATE_VERSION=1.37.0
PODMAN_COMPOSE_VERSION=1.6.0
STATE=target/container
VENV=$STATE/venv
IMAGE=localhost/splinetrack:latest
BASE_IMAGE=localhost/debian:bookworm-minbase
NAME=splinetrack-smoke
PROJECT=splinetrack-smoke
HEALTHY_TARGET_S=${HEALTHY_TARGET_S:-2}
MAX_IMAGE_MB=80
T0=$SECONDS
FAILED=0
mkdir -p "$STATE"

# Every podman call is bounded: this function runs the podman binary under timeout(1) (60 s, or
# PODMAN_TIMEOUT_S for one call). A longer call (the image build) sets its own timeout.
podman() { timeout --foreground --kill-after=30 "${PODMAN_TIMEOUT_S:-60}" "$(type -P podman)" "$@"; }

pass() { echo "PASS $*"; }
fail() { echo "FAIL $*"; FAILED=$((FAILED + 1)); }
check() { # DESCRIPTION COMMAND...: PASS when the command succeeds
  local what=$1; shift
  if "$@"; then pass "$what"; else fail "$what"; fi
}
to() { # FILE COMMAND...: the command with its output in FILE (shown when it fails)
  local out=$1; shift
  "$@" >"$out" 2>&1 || { tail -20 "$out"; return 1; }
}
finish() {
  echo "smoke: $FAILED failed check(s), $((SECONDS - T0)) s"
  [[ $FAILED -eq 0 ]]
}
now() { date +%s.%N; }
since() { python3 -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):.2f}')" "$1" "$(now)"; }

# --- Python tools, pinned, in their own virtual environment -----------------------------------
if [[ ! -x "$VENV/bin/kubernetes-validate" || ! -x "$VENV/bin/podman-compose" ]] \
  || [[ "$("$VENV/bin/kubernetes-validate" --version 2>/dev/null)" != *"$KUBERNETES_VALIDATE_VERSION"* ]] \
  || [[ "$("$VENV/bin/podman-compose" --version 2>/dev/null)" != *"$PODMAN_COMPOSE_VERSION"* ]]; then
  if ! { timeout --foreground --kill-after=30 120 python3 -m venv "$VENV" \
      && timeout --foreground --kill-after=30 600 "$VENV/bin/pip" install --quiet --disable-pip-version-check \
        "kubernetes-validate==$KUBERNETES_VALIDATE_VERSION" "podman-compose==$PODMAN_COMPOSE_VERSION"; }; then
    echo "FAIL python tools: python3 -m venv and pip install kubernetes-validate==$KUBERNETES_VALIDATE_VERSION" \
      "podman-compose==$PODMAN_COMPOSE_VERSION failed or took over 2 + 10 min (is PyPI reachable?)"
    FAILED=$((FAILED + 1))
    echo "smoke: $FAILED failed check(s), $((SECONDS - T0)) s"
    exit 1
  fi
fi

# --- 1. The Kubernetes example and the stop periods (no containers needed) ---------------------
# kubernetes-validate carries the schemas; run in a network namespace of its own (unshare -n), it
# proves it needs no network. Where no namespace can be made, it runs with the network, and says so.
OFFLINE=()
how="with the network: unshare -n is not available here, so not shown offline"
if unshare -n true 2>/dev/null; then OFFLINE=(unshare -n); how=offline; fi
for k in 1.30.0 "$KUBERNETES_VALIDATE_VERSION"; do
  check "deploy/kubernetes/*.yaml valid for Kubernetes $k (kubernetes-validate --strict, $how)" \
    timeout --foreground --kill-after=30 120 "${OFFLINE[@]}" "$VENV/bin/kubernetes-validate" --strict --quiet -k "$k" deploy/kubernetes/*.yaml
done
check "stop periods: drain + grace fit the compose stop_grace_period and the pod's terminationGracePeriodSeconds" \
  "$VENV/bin/python" - <<'EOF'
import yaml
def seconds(s):
    s = str(s)
    return float(s[:-2]) / 1000 if s.endswith("ms") else float(s.rstrip("s"))
ok = True
svc = yaml.safe_load(open("docker/compose.yaml"))["services"]["splinetrack-1"]
env = svc["environment"]
total = (int(env["SPLINETRACK_DRAIN_MS"]) + int(env["SPLINETRACK_GRACE_MS"])) / 1000
print(f"  compose: drain + grace = {total} s, stop_grace_period {svc['stop_grace_period']}")
ok &= total < seconds(svc["stop_grace_period"])
dep = yaml.safe_load(open("deploy/kubernetes/deployment.yaml"))["spec"]["template"]["spec"]
env = {e["name"]: e["value"] for e in dep["containers"][0]["env"] if "value" in e}
total = (int(env["SPLINETRACK_DRAIN_MS"]) + int(env["SPLINETRACK_GRACE_MS"])) / 1000
print(f"  kubernetes: drain + grace = {total} s, terminationGracePeriodSeconds {dep['terminationGracePeriodSeconds']}")
ok &= total < dep["terminationGracePeriodSeconds"]
res = dep["containers"][0]["resources"]["limits"]
print(f"  limits: compose {svc['deploy']['resources']['limits']}, kubernetes {res}")
ok &= int(env["SPLINETRACK_WORKERS"]) == int(res["cpu"])
ok &= int(svc["environment"]["SPLINETRACK_WORKERS"]) == int(float(svc["deploy"]["resources"]["limits"]["cpus"]))
raise SystemExit(0 if ok else 1)
EOF
check "memory: the service's own budgets under each deployment's environment fit its memory limit" \
  "$VENV/bin/python" - <<'EOF'
import re, yaml
# sizes as the service reads them (8MiB, 256MiB, 16MiB, plain bytes), compose's (1g = 1 GiB) and
# Kubernetes' quantities (1Gi; 512M is decimal)
UNITS = {"": 1, "b": 1, "k": 1024, "m": 1024**2, "g": 1024**3, "ki": 1024, "mi": 1024**2,
         "gi": 1024**3, "kib": 1024, "mib": 1024**2, "gib": 1024**3, "kb": 1000, "mb": 1000**2,
         "gb": 1000**3}
def size(s, kubernetes=False):
    m = re.fullmatch(r"\s*([0-9.]+)\s*([A-Za-z]*)\s*", str(s))
    n, unit = float(m[1]), m[2]
    if kubernetes and unit in ("k", "M", "G"):
        return n * {"k": 1e3, "M": 1e6, "G": 1e9}[unit]
    return n * UNITS[unit.lower()]
MiB = 1024**2
# The service's defaults (docs/api.md "Configuration") where an environment leaves one out.
DEFAULTS = {"SPLINETRACK_BODY_BUDGET": "256MiB", "SPLINETRACK_CACHE_ENTRIES": "4096",
            "SPLINETRACK_MAX_RESPONSE": "16MiB"}
def budget(env, cpus):
    get = lambda k: env.get(k, DEFAULTS.get(k))
    workers = int(get("SPLINETRACK_WORKERS") or cpus)
    body = size(get("SPLINETRACK_BODY_BUDGET"))
    entries = int(get("SPLINETRACK_CACHE_ENTRIES"))
    response = size(get("SPLINETRACK_MAX_RESPONSE"))
    return [
        ("bodies held and grids being read (body budget)", body),
        ("their parsed documents (as much again)", body),
        # docs/performance.md "Load test": the three caches full at 4096 entries measured about 110 MB
        (f"caches at {entries} entries (110 MB per 4096, measured)", 110e6 * entries / 4096),
        (f"responses built: {workers} workers x 2 x max response", workers * 2 * response),
        ("binary, stacks", 30e6),
    ]
ok = True
svc = yaml.safe_load(open("docker/compose.yaml"))["services"]["splinetrack-1"]
limits = svc["deploy"]["resources"]["limits"]
c = yaml.safe_load(open("deploy/kubernetes/deployment.yaml"))["spec"]["template"]["spec"]["containers"][0]
for name, env, cpus, limit in [
    ("compose", svc["environment"], limits["cpus"], size(limits["memory"])),
    ("kubernetes", {e["name"]: e["value"] for e in c["env"] if "value" in e}, c["resources"]["limits"]["cpu"],
     size(c["resources"]["limits"]["memory"], kubernetes=True)),
]:
    parts = budget(env, int(float(cpus)))
    total = sum(b for _, b in parts)
    print(f"  {name}: " + " + ".join(f"{b / MiB:.0f}" for _, b in parts)
          + f" = {total / MiB:.0f} MiB within the {limit / MiB:.0f} MiB limit: {total <= limit}")
    ok &= total <= limit
print("  (" + "; ".join(w for w, _ in parts) + ")")
raise SystemExit(0 if ok else 1)
EOF

# --- Can this machine run containers? -----------------------------------------------------------
skip() {
  echo "SKIP containers: $* -- the image, container and compose checks did not run"
  finish
  exit $?
}
[[ $(id -u) -eq 0 ]] || skip "not root (this script runs podman rootful)"
missing=()
for tool in podman runc debootstrap; do type -P "$tool" >/dev/null || missing+=("$tool"); done
if [[ ${#missing[@]} -gt 0 ]]; then
  command -v apt-get >/dev/null || skip "no apt-get to install ${missing[*]}"
  echo "installing ${missing[*]} (Debian)"
  export DEBIAN_FRONTEND=noninteractive
  { timeout --foreground --kill-after=30 300 apt-get update -qq && timeout --foreground --kill-after=30 600 apt-get install -y -qq --no-install-recommends \
      podman runc debootstrap >/dev/null && apt-get clean; } || skip "could not install ${missing[*]}"
fi
# runc and cgroupfs: no systemd here, and crun's defaults fail in some VMs; no default ulimits
# (podman's nofile/nproc defaults may exceed what the machine allows a container).
export CONTAINERS_CONF=$PWD/$STATE/containers.conf
cat > "$CONTAINERS_CONF" <<'EOF'
[containers]
default_ulimits = []
[engine]
runtime = "runc"
cgroup_manager = "cgroupfs"
events_logger = "file"
EOF
podman_long() { PODMAN_TIMEOUT_S=120 podman "$@"; }
PODMAN=(podman_long)
"${PODMAN[@]}" info >/dev/null 2>"$STATE/podman-info.err" \
  || skip "podman info failed: $(tail -1 "$STATE/podman-info.err")"

cleanup() {
  PODMAN_TIMEOUT_S=30 podman rm -f -t 0 "$NAME" >/dev/null 2>&1 || true
  [[ -n "${COMPOSE_UP:-}" ]] && timeout --foreground --kill-after=30 60 "$VENV/bin/podman-compose" -p "$PROJECT" -f docker/compose.yaml \
    --in-pod false down -t 2 >/dev/null 2>&1 || true
  [[ -n "${SLOW_PID:-}" ]] && kill "$SLOW_PID" 2>/dev/null || true
}
trap cleanup EXIT
cleanup

# --- 2. The images -------------------------------------------------------------------------------
t=$(now)
if ! podman image exists "$BASE_IMAGE"; then
  timeout --foreground --kill-after=30 900 bash docker/base-image.sh || { fail "base image $BASE_IMAGE (docker/base-image.sh)"; finish; exit 1; }
fi
echo "base image $BASE_IMAGE ready ($(since "$t") s)"
if ! "${PODMAN[@]}" run --rm --network host --read-only "$BASE_IMAGE" true >/dev/null 2>"$STATE/run.err"; then
  skip "podman cannot run a container here: $(grep -v 'level=error msg="unable to get systemd' "$STATE/run.err" | tail -1)"
fi

t=$(now)
if [[ -z "${SPLINETRACK:-}" ]]; then
  timeout --foreground --kill-after=30 1800 cargo build --release --locked --quiet --bin splinetrack
  SPLINETRACK=target/release/splinetrack
fi
echo "binary $SPLINETRACK ready ($(since "$t") s)"
# The context holds only the binary (see docker/Dockerfile), without its debug information.
mkdir -p "$STATE/context"
if command -v objcopy >/dev/null; then
  objcopy --strip-debug "$SPLINETRACK" "$STATE/context/splinetrack.new"
else
  cp "$SPLINETRACK" "$STATE/context/splinetrack.new"
fi
# the same bytes keep the same mtime, so podman's layer cache holds
if cmp -s "$STATE/context/splinetrack.new" "$STATE/context/splinetrack"; then
  rm "$STATE/context/splinetrack.new"
else
  mv "$STATE/context/splinetrack.new" "$STATE/context/splinetrack"
fi
t=$(now)
if PODMAN_TIMEOUT_S=900 podman build --format docker --network host -f docker/Dockerfile --target runtime-prebuilt \
     --build-arg RUNTIME_BASE="$BASE_IMAGE" -t "$IMAGE" "$STATE/context" >"$STATE/build.log" 2>&1; then
  pass "image $IMAGE built ($(since "$t") s)"
else
  tail -20 "$STATE/build.log"; fail "image $IMAGE built"; finish; exit 1
fi
size=$(podman image inspect --format '{{.Size}}' "$IMAGE")
mb=$(( size / 1000000 ))
check "image size $mb MB ($size bytes) < $MAX_IMAGE_MB MB" test "$mb" -lt "$MAX_IMAGE_MB"
hc=$(podman image inspect --format '{{json .HealthCheck.Test}}' "$IMAGE")
check "the image's HEALTHCHECK is the binary's own probe: $hc" \
  grep -q '"/usr/local/bin/splinetrack","healthcheck"' <<<"$hc"
check "the image's user is 10001:10001" test "$(podman image inspect --format '{{.Config.User}}' "$IMAGE")" = 10001:10001

# --- The container ---------------------------------------------------------------------------------
PORT=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
URL=http://127.0.0.1:$PORT
DRAIN_MS=1500
# long enough for the slow request below on a busy machine
GRACE_MS=20000
# Host networking, bound to 127.0.0.1 only; the root file system read-only and, unlike podman's
# default, no writable tmpfs on /tmp, /var/tmp, /run either (as under Docker and Kubernetes).
t_start=$(now)
"${PODMAN[@]}" run -d --name "$NAME" --network host --read-only --read-only-tmpfs=false \
  --cap-drop ALL --security-opt no-new-privileges \
  -e SPLINETRACK_ADDR="127.0.0.1:$PORT" -e SPLINETRACK_DRAIN_MS=$DRAIN_MS -e SPLINETRACK_GRACE_MS=$GRACE_MS \
  -e SPLINETRACK_WORKERS=2 "$IMAGE" >/dev/null 2>"$STATE/run.err" \
  || { cat "$STATE/run.err"; fail "container started"; finish; exit 1; }
# No systemd here, so podman's healthcheck timer is not set up (it says so on stderr): run the
# image's HEALTHCHECK ourselves until it passes.
HEALTHY_WAIT_S=10
healthy=
while python3 -c "import sys; sys.exit(float('$(since "$t_start")') >= $HEALTHY_WAIT_S)"; do
  if PODMAN_TIMEOUT_S=5 podman healthcheck run "$NAME" >/dev/null 2>&1; then healthy=$(since "$t_start"); break; fi
  sleep 0.05
done
if [[ -n "$healthy" ]]; then
  check "healthy by the image's HEALTHCHECK $healthy s after podman run (target < $HEALTHY_TARGET_S s)" \
    python3 -c "import sys; sys.exit(float('$healthy') >= float('$HEALTHY_TARGET_S'))"
else
  podman logs "$NAME" 2>&1 | tail -5
  fail "healthy by the image's HEALTHCHECK within $HEALTHY_WAIT_S s of podman run (gave up after $(since "$t_start") s)"
  finish; exit 1
fi
check "podman reports the container healthy" test "$(podman inspect --format '{{.State.Health.Status}}' "$NAME")" = healthy

post() { # PATH FILE OUT: prints the status
  curl -s -m 60 -o "$3" -w '%{http_code}' -X POST "$URL$1" -H 'content-type: application/json' --data-binary "@$2"
}
# answer CODE FILE KIND: prints a summary of the answer; exits non-zero unless it is as expected
answer() {
  python3 - "$@" <<'EOF'
import json, sys
code, path, kind = sys.argv[1:]
try:
    d = json.load(open(path))
except ValueError:
    print(f"{code}, not JSON"); sys.exit(1)
if kind == "scenario":
    cells = d.get("cells") or []
    good = sum(c.get("status") == "certified" for c in cells)
    print(f"{code}, status {d.get('status')}, {good}/{len(cells)} cells certified")
    ok = d.get("status") == "certified" and cells and good == len(cells)
else:
    route, status = d.get("route") or [], (d.get("result") or {}).get("status")
    print(f"{code}, result status {status}, a route through {len(route)} cells")
    ok = status == "certified" and route
sys.exit(0 if code == "200" and ok else 1)
EOF
}
code=$(post /v1/scenarios examples/figure-eight.json "$STATE/scenario.json")
if msg=$(answer "$code" "$STATE/scenario.json" scenario); then ok=pass; else ok=fail; fi
$ok "POST /v1/scenarios examples/figure-eight.json: $msg"
code=$(post /v1/plan examples/plan-corridor.json "$STATE/plan.json")
if msg=$(answer "$code" "$STATE/plan.json" plan); then ok=pass; else ok=fail; fi
$ok "POST /v1/plan examples/plan-corridor.json: $msg"

pid=$(podman inspect --format '{{.State.Pid}}' "$NAME")
uids=$(awk '/^Uid:/ {print $2, $3, $4, $5}' "/proc/$pid/status")
check "the server process (host pid $pid) runs as uid 10001 (real, effective, saved, fs: $uids)" \
  test "$uids" = "10001 10001 10001 10001"
check "podman exec id: $(podman exec "$NAME" id 2>&1)" test "$(podman exec "$NAME" id -u)" = 10001
check "root file system read-only (HostConfig.ReadonlyRootfs)" \
  test "$(podman inspect --format '{{.HostConfig.ReadonlyRootfs}}' "$NAME")" = true
ro=$(podman exec --user 0 "$NAME" sh -c 'for d in / /tmp /usr/local/bin; do touch "$d/.probe" 2>&1; done' || true)
check "even root cannot write to /, /tmp, /usr/local/bin: $(grep -c 'Read-only file system' <<<"$ro")/3 refused" \
  test "$(grep -c 'Read-only file system' <<<"$ro")" -eq 3
mem=$(podman stats --no-stream --format '{{.MemUsage}}' "$NAME" 2>/dev/null || echo unknown)
echo "memory in use after the scenario and the plan: $mem"

# SIGTERM during a slow request: a rollout of 400 unicycles (3-7 s of one worker), with the
# signal 0.5 s into it. Shown: the request had been sent before the signal (curl's pretransfer
# time) and ended after it, with 200 and its whole answer; /readyz turned 503 while /healthz
# stayed 200; once the drain was over, with the request still running, a new connection was
# refused; and the process exited with status 0.
python3 - "$STATE/slow.json" <<'EOF'
import json, sys
fig = json.load(open("examples/figure-eight.json"))
json.dump({"scenario": fig, "rollout": {"random_agents": {"count": 400, "seed": 1},
           "model": {"kind": "unicycle", "lookahead": 0.1}, "dt": 1e-3, "horizon": 19.9,
           "sample_every": 100000}}, open(sys.argv[1], "w"))
EOF
rm -f "$STATE/slow.code" "$STATE/slow.end"
t_req=$(now)
( curl -s -m 60 -o "$STATE/slow.out" -w '%{http_code} %{time_pretransfer}' -X POST "$URL/v1/rollouts" \
    -H 'content-type: application/json' --data-binary "@$STATE/slow.json" > "$STATE/slow.code" || true
  now > "$STATE/slow.end" ) &
SLOW_PID=$!
sleep 0.5
t_term=$(now)
PODMAN_TIMEOUT_S=10 podman kill --signal TERM "$NAME" >/dev/null
ready_503=
for _ in $(seq 1 30); do
  c=$(curl -s -m 1 -o /dev/null -w '%{http_code}' "$URL/readyz" || true)
  if [[ "$c" == 503 ]]; then ready_503=$(since "$t_term"); break; fi
  sleep 0.05
done
check "/readyz answers 503 during the drain (${ready_503:-never} s after SIGTERM)" test -n "$ready_503"
hz=$(curl -s -m 1 -o /dev/null -w '%{http_code}' "$URL/healthz" || true)
check "/healthz still answers 200 during the drain ($hz)" test "$hz" = 200
# after the drain: no new connection, while the slow request still runs
python3 -c "import sys, time; time.sleep(max(0.0, float(sys.argv[1]) + $DRAIN_MS / 1000 + 0.3 - time.time()))" "$t_term"
t_probe=$(now)
curl -s -m 2 -o /dev/null "$URL/healthz" && probe=0 || probe=$?
running=no
[[ -s "$STATE/slow.end" ]] || running=yes
check "a new connection $(since "$t_term") s after SIGTERM (drain $DRAIN_MS ms) is refused (curl exit $probe; 7 is refused)" \
  test "$probe" = 7
# (on a machine fast enough to finish the rollout within the drain, that case is not exercised:
# said, not failed, so that a faster machine does not turn the check red)
if [[ "$running" == yes ]]; then
  pass "... while the slow request still ran"
else
  echo "NOTE the slow request had ended before the probe: the refusal while it runs was not exercised"
fi
wait "$SLOW_PID" || true
SLOW_PID=
read -r slow_code slow_sent < "$STATE/slow.code" || true
slow_end=$(cat "$STATE/slow.end" 2>/dev/null || echo 0)
check "the slow request was in flight at SIGTERM and completed: $slow_code, sent $(python3 -c "import sys; print(f'{float(sys.argv[1]):.2f}')" "${slow_sent:-nan}") s after it started, SIGTERM $(python3 -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):.2f}')" "$t_req" "$t_term") s after, its end $(python3 -c "import sys; print(f'{float(sys.argv[2]) - float(sys.argv[1]):.2f}')" "$t_term" "$slow_end") s after SIGTERM" \
  python3 -c '
import json, sys
code, sent, t_req, t_term, end, t_probe, out = sys.argv[1:]
sent_at = float(t_req) + float(sent or "nan")
ok = code == "200" and sent_at < float(t_term) < float(end)
ok = ok and json.load(open(out))["summary"]["agents"] == 400
sys.exit(not ok)' "${slow_code:-none}" "${slow_sent:-}" "$t_req" "$t_term" "$slow_end" "$t_probe" "$STATE/slow.out"
status=$(PODMAN_TIMEOUT_S=40 podman wait "$NAME" 2>/dev/null || echo timeout)
check "the container exited with status $status ($(since "$t_term") s after SIGTERM)" test "$status" = 0
PODMAN_TIMEOUT_S=30 podman rm -f "$NAME" >/dev/null 2>&1 || true

# --- 3. docker/compose.yaml with podman-compose ------------------------------------------------------
# Its Redis and nginx come from a registry; here one image with Debian's redis-server and nginx-light
# stands in for both (built once on the base image, kept like the others).
DEPS_IMAGE=localhost/splinetrack-smoke-deps:latest
if ! podman image exists "$DEPS_IMAGE"; then
  t=$(now)
  printf 'FROM %s\nRUN apt-get update && apt-get install -y --no-install-recommends redis-server nginx-light && rm -rf /var/lib/apt/lists/*\n' \
    "$BASE_IMAGE" > "$STATE/deps.Containerfile"
  if PODMAN_TIMEOUT_S=600 podman build --network host -f "$STATE/deps.Containerfile" -t "$DEPS_IMAGE" "$STATE" \
       >"$STATE/deps-build.log" 2>&1; then
    pass "image $DEPS_IMAGE (Debian's redis-server and nginx-light for the compose file) built ($(since "$t") s)"
  else
    tail -20 "$STATE/deps-build.log"; fail "image $DEPS_IMAGE built"
  fi
fi
export SPLINETRACK_REDIS_IMAGE=$DEPS_IMAGE SPLINETRACK_PROXY_IMAGE=$DEPS_IMAGE
COMPOSE=(timeout --foreground --kill-after=30 120 "$VENV/bin/podman-compose" -p "$PROJECT" -f docker/compose.yaml --in-pod false)
export SPLINETRACK_PORT=$PORT
check "podman-compose $PODMAN_COMPOSE_VERSION config" to "$STATE/compose-config.yaml" "${COMPOSE[@]}" config
COMPOSE_UP=1
if "${COMPOSE[@]}" up -d --no-build >"$STATE/compose-up.log" 2>&1; then
  pass "podman-compose up -d: Redis, two replicas, nginx on 127.0.0.1:$PORT"
  declare -A ip=()
  for n in 1 2; do
    cname=$(podman ps --filter "label=io.podman.compose.project=$PROJECT" \
      --filter "label=com.docker.compose.service=splinetrack-$n" --format '{{.Names}}' | head -1)
    healthy=
    for _ in $(seq 1 100); do
      if PODMAN_TIMEOUT_S=5 podman healthcheck run "$cname" >/dev/null 2>&1; then healthy=1; break; fi
      sleep 0.1
    done
    check "compose replica $cname healthy by its healthcheck" test -n "$healthy"
    check "compose replica $cname: memory limit $(podman inspect --format '{{.HostConfig.Memory}}' "$cname") bytes, read-only $(podman inspect --format '{{.HostConfig.ReadonlyRootfs}}' "$cname")" \
      test "$(podman inspect --format '{{.HostConfig.Memory}} {{.HostConfig.ReadonlyRootfs}}' "$cname")" = "1073741824 true"
    ip[$n]=$(podman inspect --format '{{range .NetworkSettings.Networks}}{{.IPAddress}} {{end}}' "$cname" | awk '{print $1}')
  done
  ready=
  for _ in $(seq 1 100); do
    if curl -sf -m 2 -o /dev/null "$URL/readyz"; then ready=1; break; fi
    sleep 0.1
  done
  check "compose front answers /readyz on 127.0.0.1:$PORT (published port)" test -n "$ready"
  # each replica on its own address (the project's network, reachable from this host as root)
  r1=http://${ip[1]}:8080 r2=http://${ip[2]}:8080
  check "replica 1 ($r1) and replica 2 ($r2) answer on their own addresses" \
    bash -c "curl -sf -m 2 -o /dev/null $r1/readyz && curl -sf -m 2 -o /dev/null $r2/readyz"
  id=$(curl -s -m 30 -X POST -H 'content-type: application/json' --data-binary @examples/two-cells.json \
    "$r1/v1/scenarios" | python3 -c 'import json, sys; print(json.load(sys.stdin)["id"])' 2>/dev/null || true)
  check "a scenario POSTed on replica 1 ($id)" test -n "$id"
  got=
  for _ in $(seq 1 50); do # the write to Redis is in the background
    got=$(curl -s -m 5 -o /dev/null -w '%{http_code}' "$r2/v1/scenarios/$id/controller")
    [[ "$got" == 200 ]] && break
    sleep 0.1
  done
  check "... its controller fetched on replica 2 from the shared store ($got)" test "$got" = 200
  check "... and through the front, twice (both replicas, round robin)" \
    bash -c "curl -sf -m 5 -o /dev/null $URL/v1/scenarios/$id && curl -sf -m 5 -o /dev/null $URL/v1/scenarios/$id"
  store=$(curl -s -m 2 "$r2/readyz")
  check "replica 2's /readyz reports the store: $store" grep -q '"store":"up"' <<<"$store"
else
  tail -20 "$STATE/compose-up.log"; fail "podman-compose up -d"
fi
check "podman-compose down" to "$STATE/compose-down.log" "${COMPOSE[@]}" down -t 15
check "no container of the smoke test is left" \
  test -z "$(podman ps -a -q --filter "label=io.podman.compose.project=$PROJECT"; podman ps -a -q --filter "name=^$NAME\$")"
COMPOSE_UP=

finish
