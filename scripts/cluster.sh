#!/usr/bin/env bash
# A local showroomd cluster, as deploy/kubernetes runs one: N replicas on loopback sharing one
# --scene-dir (and one token file), behind Debian's nginx configured from the Ingresses'
# annotations (deploy/local/nginx-conf.sh): renders, streams and picks hashed on ?scene= to one
# replica, uploads to any. It stays in the foreground and keeps the replicas running:
#   - a replica that dies is started again after a second (what a Deployment does);
#   - SIGHUP restarts the replicas one at a time (SIGTERM: it drains, then exits; the next one
#     goes once the new one answers /healthz): a rolling restart;
#   - SIGINT or SIGTERM stops them all (each drains), then nginx.
#   scripts/cluster.sh [--port 8080] [--dir DIR] [--tokens FILE] N [-- SHOWROOMD_FLAG...]
# The balancer listens on 127.0.0.1:PORT, the replicas on PORT+1..PORT+N. DIR (default a new
# /tmp/showroom-cluster-PORT.XXXXXX) holds scenes/ (the shared --scene-dir), the logs,
# replica-K.pid and nginx.conf. SHOWROOMD: the daemon (default build/bin/showroomd; scripts/build.sh builds it).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
port=8080 dir="" tokens="" n="" extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --port) port="$2"; shift 2 ;;
    --dir) dir="$2"; shift 2 ;;
    --tokens) tokens="$2"; shift 2 ;;
    --) shift; extra=("$@"); break ;;
    -h|--help) sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) [ -z "$n" ] && [[ "$1" =~ ^[1-9][0-9]?$ ]] || { echo "cluster: unexpected argument: $1 (--help)" >&2; exit 2; }
       n="$1"; shift ;;
  esac
done
[ -n "$n" ] || { echo "cluster: give the number of replicas (--help)" >&2; exit 2; }
daemon="${SHOWROOMD:-$root/build/bin/showroomd}"
[ -x "$daemon" ] || { echo "cluster: no showroomd at $daemon (scripts/build.sh builds it, or set SHOWROOMD)" >&2; exit 2; }
command -v nginx >/dev/null || { echo "cluster: nginx is not installed (apt-get install nginx)" >&2; exit 2; }
[ -n "$dir" ] || dir=$(mktemp -d "/tmp/showroom-cluster-$port.XXXXXX")
mkdir -p "$dir"
[ -O "$dir" ] && [ ! -L "$dir" ] || { echo "cluster: $dir is not a folder of this user's" >&2; exit 2; }
mkdir -p -m 700 "$dir/scenes"
mkdir -p "$dir/nginx-tmp"
# nginx's workers run as nobody when it is started as root: they need to pass through the folder
# (to nginx-tmp), not to list it; the scenes and the tokens stay the daemons' user's.
chmod 711 "$dir"
flags=(--host 127.0.0.1 --scene-dir "$dir/scenes")
if [ -n "$tokens" ]; then
  install -m 600 "$tokens" "$dir/tokens"
  flags+=(--auth-token-file "$dir/tokens")
fi
log() { echo "cluster: $*"; }
now() { date +%s.%N; }
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.2f", b - a }'; }

declare -a pid=() rport=()
for ((k = 1; k <= n; ++k)); do rport[k]=$((port + k)); done
start_replica() {
  local k="$1"
  "$daemon" --port "${rport[k]}" "${flags[@]}" ${extra[@]+"${extra[@]}"} >>"$dir/replica-$k.log" 2>&1 &
  pid[k]=$!
  echo "${pid[k]}" > "$dir/replica-$k.pid"
}
healthy() {  # waits until replica $1 answers /healthz (60 s at most)
  local k="$1" i
  for ((i = 0; i < 600; ++i)); do
    curl -fsS -o /dev/null --max-time 2 "http://127.0.0.1:${rport[k]}/healthz" 2>/dev/null && return 0
    kill -0 "${pid[k]}" 2>/dev/null || return 1
    sleep 0.1
  done
  return 1
}
back() {  # starts replica $1 again and says whether it answers
  start_replica "$1"
  if healthy "$1"; then log "replica $1: back (pid ${pid[$1]})"; else log "replica $1 did not come back; see $dir/replica-$1.log"; fi
}
gone() {  # waits until the process $1 has exited, whatever signals arrive meanwhile
  while kill -0 "$1" 2>/dev/null; do wait "$1" 2>/dev/null || true; done
}

stopping=0 roll_asked=0
trap 'roll_asked=1' HUP
trap 'stopping=1' INT TERM
stop_all() {
  log "stopping"
  for ((k = 1; k <= n; ++k)); do kill -TERM "${pid[k]}" 2>/dev/null || true; done
  for ((k = 1; k <= n; ++k)); do gone "${pid[k]}"; done
  [ -n "${nginx_pid:-}" ] && { kill -QUIT "$nginx_pid" 2>/dev/null || true; gone "$nginx_pid"; }
  log "stopped"
}

t0=$(now)
for ((k = 1; k <= n; ++k)); do start_replica "$k"; done
for ((k = 1; k <= n; ++k)); do
  healthy "$k" || { log "replica $k did not start; its log, $dir/replica-$k.log:"; tail -20 "$dir/replica-$k.log" >&2; stop_all; exit 1; }
done
"$root/deploy/local/nginx-conf.sh" "$port" "$dir" "${rport[@]:1}" > "$dir/nginx.conf"
nginx -e "$dir/nginx-error.log" -c "$dir/nginx.conf" -g 'daemon off;' &
nginx_pid=$!
for ((i = 0; i < 100; ++i)); do
  curl -fsS -o /dev/null --max-time 2 "http://127.0.0.1:$port/healthz" 2>/dev/null && break
  kill -0 "$nginx_pid" 2>/dev/null || { log "nginx did not start:"; cat "$dir/nginx-error.log" >&2; stop_all; exit 1; }
  sleep 0.1
done
log "ready in $(since "$t0") s: http://127.0.0.1:$port/ (replicas on ports ${rport[*]:1}; files in $dir)"

roll() {
  local t k
  t=$(now)
  log "rolling restart of $n replicas"
  for ((k = 1; k <= n; ++k)); do
    [ "$stopping" = 0 ] || return 0
    log "replica $k: SIGTERM (drains, then exits)"
    kill -TERM "${pid[k]}" 2>/dev/null || true
    gone "${pid[k]}"
    back "$k"
  done
  log "rolled $n replicas in $(since "$t") s"
}

# Polled, not `wait -n`: a child reaped while the shell ran something else (a respawn's health
# check) never wakes `wait -n`, and a signal waits for the next child to exit. A sleep waited on
# by its pid returns at once when a trapped signal comes.
while [ "$stopping" = 0 ]; do
  sleep 0.5 &
  wait $! 2>/dev/null || true
  [ "$stopping" = 0 ] || break
  if [ "$roll_asked" = 1 ]; then roll_asked=0; roll; fi
  kill -0 "$nginx_pid" 2>/dev/null || { log "nginx exited; see $dir/nginx-error.log"; stopping=1; break; }
  for ((k = 1; k <= n; ++k)); do
    kill -0 "${pid[k]}" 2>/dev/null && continue
    [ "$stopping" = 0 ] || break
    log "replica $k (port ${rport[k]}) exited; starting it again in 1 s"
    sleep 1
    back "$k"
  done
done
stop_all
