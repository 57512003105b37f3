#!/usr/bin/env bash
# The `ray job submit` recipe of docs/large_corpora.md, tried on one machine: a token-authenticated
# head with the dashboard (the job API), a job with a runtime_env (env_vars), a job with a
# working_dir (a folder holding a relative corpus list), and a submit without the token; both
# jobs' datasets are compared byte for byte with a local conversion of the same inputs.
#
# Needs the Ray extra (`make install`) and the demo recordings (`make demo-data`). The dashboard's
# own dependencies (Ray's `default` extra) go into a throw-away folder on PYTHONPATH, so the
# project's venv is left as it is. Run from the repository root: `bash scripts/try_ray_job_submit.sh`.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
BIN="$ROOT/.venv/bin"
WORK="$(mktemp -d /tmp/gd-rayjob.XXXXXX)"
HEAD_PID=""
cleanup() {
  if [ -n "$HEAD_PID" ]; then kill -- "-$HEAD_PID" 2>/dev/null || true; sleep 2; kill -9 -- "-$HEAD_PID" 2>/dev/null || true; fi
  rm -rf "$WORK"
}
trap cleanup EXIT

# Ray's `default` extra, as its metadata lists it, into a folder of its own
deps="$("$BIN/python" - <<'PY'
import importlib.metadata as md
reqs = [r.split(";")[0].strip() for r in md.requires("ray") or [] if 'extra == "default"' in r]
print(" ".join(sorted(set(reqs))))
PY
)"
"$BIN/python" -m pip install -q --target "$WORK/dash" $deps
export PYTHONPATH="$WORK/dash" RAY_TMPDIR="$WORK/rt"
mkdir -p "$RAY_TMPDIR" "$WORK/wd"
RAY_AUTH_TOKEN="$("$BIN/python" -c 'import secrets; print(secrets.token_hex(32))')"
export RAY_AUTH_TOKEN
free_port() { "$BIN/python" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
PORT="$(free_port)"; DASH="$(free_port)"
setsid "$BIN/ray" start --head --block --port="$PORT" --num-cpus=2 --dashboard-host=127.0.0.1 \
  --dashboard-port="$DASH" --include-dashboard=true > "$WORK/head.log" 2>&1 &
HEAD_PID=$!
URL="http://127.0.0.1:$DASH"
ls "$ROOT/recordings/speaker_a.mcap" "$ROOT/recordings/speaker_b.bag" > "$WORK/wd/list.txt"
"$BIN/gesturedata" convert --from-list "$WORK/wd/list.txt" -o "$WORK/local" > /dev/null 2>&1

# the job API answers once the node's dashboard agent is up (20-40 s after the head here)
submit() {  # submit LOG ARGS...: retried while no agent is up yet
  local log="$1"; shift
  for _ in $(seq 1 40); do
    if "$BIN/ray" job submit --address "$URL" "$@" > "$log" 2>&1; then return 0; fi
    grep -q "No available agent\|Failed to connect" "$log" || return 1
    sleep 3
  done
  return 1
}
same() { cmp -s "$1/frames.parquet" "$WORK/local/frames.parquet" && cmp -s "$1/units.parquet" "$WORK/local/units.parquet"; }

t0=$(date +%s)
submit "$WORK/env.log" --runtime-env-json '{"env_vars": {"OMP_NUM_THREADS": "1"}}' \
  -- "$BIN/gesturedata" convert --executor ray --from-list "$WORK/wd/list.txt" -o "$WORK/job_env"
echo "job with a runtime_env (env_vars): succeeded after $(( $(date +%s) - t0 )) s; dataset identical to local: $(same "$WORK/job_env" && echo yes || echo NO)"
submit "$WORK/wd.log" --working-dir "$WORK/wd" \
  -- "$BIN/gesturedata" convert --executor ray --from-list list.txt -o "$WORK/job_wd"
echo "job with a working_dir (a relative --from-list inside it): succeeded; dataset identical to local: $(same "$WORK/job_wd" && echo yes || echo NO)"
if RAY_AUTH_TOKEN=invalid "$BIN/ray" job submit --address "$URL" -- echo hi > "$WORK/bad.log" 2>&1; then
  echo "a submit with a wrong token was accepted" >&2; exit 1
fi
echo "a submit with a wrong token: refused ($(grep -o 'Invalid authentication token' "$WORK/bad.log" | head -1))"
