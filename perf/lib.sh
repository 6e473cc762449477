# Shared preamble of the perf/ scripts. Source it first: `. "$(dirname "$0")/lib.sh"`.
#   - moves to the repository root;
#   - PDFATIGUE: the binary (default build/pdfatigue); perf_build builds it with `make build` if
#     it is missing and stops if there is still none;
#   - PY: Debian's /usr/bin/python3 (which has numpy and matplotlib when installed), else python3;
#   - PERF_RESULTS: where tables go (default perf/results, created); PERF_COMMIT: short HEAD;
#   - NICE: the prefix every timed run gets ("nice -n 19");
#   - perf_load_check: a warning on stderr when the 1-minute load average is above 0.5 (the
#     timings of the script are then disturbed);
#   - perf_apt PACKAGE...: installs the Debian packages that are missing (as root, else sudo).
cd "$(dirname "$0")/.." || exit 2
PDFATIGUE=${PDFATIGUE:-build/pdfatigue}
PY=/usr/bin/python3
[ -x "$PY" ] || PY=python3
PERF_RESULTS=${PERF_RESULTS:-perf/results}
mkdir -p "$PERF_RESULTS"
PERF_COMMIT=$(git rev-parse --short HEAD 2>/dev/null || echo unknown)
NICE="nice -n 19"

perf_build() {
  if [ ! -x "$PDFATIGUE" ]; then
    echo "building $PDFATIGUE ..." >&2
    make build >&2 || cmake --build build >&2
  fi
  [ -x "$PDFATIGUE" ] || { echo "error: no executable $PDFATIGUE (set PDFATIGUE=...)" >&2; exit 2; }
}

perf_load_check() {
  load=$(cut -d' ' -f1 /proc/loadavg 2>/dev/null || echo 0)
  if awk -v l="$load" 'BEGIN{exit !(l > 0.5)}'; then
    echo "warning: load average $load: timings are disturbed" >&2
  fi
}

perf_apt() {
  missing=""
  for p in "$@"; do
    dpkg-query -W -f='${Status}\n' "$p" 2>/dev/null | grep -q 'install ok installed' || missing="$missing $p"
  done
  [ -z "$missing" ] && return 0
  echo "installing Debian packages:$missing" >&2
  sudo=""
  [ "$(id -u)" = 0 ] || sudo=sudo
  # shellcheck disable=SC2086
  $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $missing >&2 ||
    { $sudo apt-get update -qq >&2 && $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $missing >&2; }
}
