#!/usr/bin/env bash
# profileshift: the project's commands.
#
#   bash run.sh demo   set up .venv, then run the core's demo into out/demo
#   bash run.sh test   set up .venv and QGIS (apt), run the core suite in the
#                      venv and the QGIS plugin suite with /usr/bin/python3
#   bash run.sh zip    build dist/profileshift_qgis-<version>.zip
#
# Bootstraps a fresh Debian 12 machine when run as root (or with sudo):
# python3 -m venv .venv (apt-get install python3-venv if that fails), and
# pip install -e ".[test]" only when .venv lacks it or pyproject.toml
# changed (stamp file .venv/.profileshift-installed).  The QGIS suite needs
# Debian's QGIS 3.22 (python3-qgis, and qgis for qgis_process and the desktop
# test under xvfb-run), installed
# with apt-get only when missing; nothing is pip-installed into /usr/bin/python3.
# The report tests need Debian's chromium and poppler-utils (apt-get, when missing).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$ROOT"

VENV="$ROOT/.venv"
VPY="$VENV/bin/python"
STAMP="$VENV/.profileshift-installed"
PYTHON="${PYTHON:-python3}"
SYSTEM_PYTHON=/usr/bin/python3
# Debian packages the plugin suite needs: QGIS's Python bindings, qgis_process
# and the desktop application (in the "qgis" package), pytest/numpy for Debian's
# python3, matplotlib for the history pictures, scipy and PIL for measuring images,
# pyproj (the plugin suite checks QGIS's grid factors against it), and a virtual X
# server (xvfb-run, with xauth) for the test that starts QGIS desktop
# (tests/qgis/test_desktop.py).
QGIS_APT_PACKAGES=(python3-qgis qgis python3-pytest python3-numpy python3-matplotlib
                   python3-scipy python3-pil python3-pyproj xvfb xauth)
# Debian packages the report tests need: headless Chromium opens report.html,
# poppler-utils (pdftoppm, pdftotext) turns report.pdf into page images and text.
REPORT_APT_PACKAGES=(chromium poppler-utils)

export PIP_DISABLE_PIP_VERSION_CHECK=1
export PIP_NO_INPUT=1

log() { printf '[run.sh] %s\n' "$*" >&2; }
die() { log "error: $*"; exit 1; }

as_root() {
    if [ "$(id -u)" -eq 0 ]; then
        "$@"
    elif command -v sudo >/dev/null 2>&1; then
        sudo "$@"
    else
        die "needs root for: $*"
    fi
}

APT_UPDATED=0
# apt_install PKG...: install those of the packages that are not installed yet
# (apt-get update once per run, before the first install).
apt_install() {
    local missing=() pkg status
    for pkg in "$@"; do
        status="$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null || true)"
        [ "$status" = "install ok installed" ] || missing+=("$pkg")
    done
    [ "${#missing[@]}" -eq 0 ] && return 0
    command -v apt-get >/dev/null 2>&1 || die "apt-get not found; install ${missing[*]} by hand"
    if [ "$APT_UPDATED" -eq 0 ]; then
        log "apt-get update"
        as_root apt-get update -q
        APT_UPDATED=1
    fi
    log "apt-get install ${missing[*]}"
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
}

install_key() {
    # What the installed .venv depends on: pyproject.toml and the interpreter.
    { sha256sum pyproject.toml; "$VPY" -c 'import sys; print(sys.version)'; } | sha256sum | cut -d' ' -f1
}

ensure_venv() {
    if [ -x "$VPY" ] && ! "$VPY" -c 'import sys' >/dev/null 2>&1; then
        log "removing a broken .venv"
        rm -rf "$VENV"
    fi
    if [ ! -x "$VPY" ]; then
        log "creating .venv with $(command -v "$PYTHON")"
        if ! "$PYTHON" -m venv "$VENV"; then
            rm -rf "$VENV"
            apt_install python3-venv
            "$PYTHON" -m venv "$VENV"
        fi
    fi
    local key
    key="$(install_key)"
    if [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$key" ] && "$VPY" -c 'import profileshift, pytest' >/dev/null 2>&1; then
        return 0
    fi
    log "pip install -e .[test]"
    rm -f "$STAMP"
    "$VPY" -m pip install -q -e ".[test]"
    printf '%s\n' "$key" >"$STAMP"
}

ensure_qgis() {
    apt_install "${QGIS_APT_PACKAGES[@]}"
    [ -x "$SYSTEM_PYTHON" ] || die "$SYSTEM_PYTHON not found"
}

# run_suite NAME LOG CMD...: run a pytest command, keep its output in LOG.
run_suite() {
    local name="$1" logfile="$2"
    shift 2
    log "$name suite: $*"
    set +e
    "$@" 2>&1 | tee "$logfile"
    local rc="${PIPESTATUS[0]}"
    set -e
    return "$rc"
}

summary_of() {
    # pytest's closing line ("N passed in ...", "no tests ran in ...").
    grep -E '(passed|failed|error|skipped|no tests ran|deselected|xfailed|xpassed)' "$1" | tail -n 1 || true
}

cmd_test() {
    ensure_venv
    ensure_qgis
    apt_install "${REPORT_APT_PACKAGES[@]}"
    local logs core_rc plugin_rc
    logs="$(mktemp -d)"
    trap 'rm -rf "$logs"' RETURN

    core_rc=0
    run_suite core "$logs/core" "$VPY" -m pytest tests --ignore=tests/qgis -q || core_rc=$?

    plugin_rc=0
    run_suite plugin "$logs/plugin" env QT_QPA_PLATFORM=offscreen \
        "$SYSTEM_PYTHON" -m pytest tests/qgis -q || plugin_rc=$?

    # pytest exits 5 when it collected no test: that is a failure only when
    # both suites collected nothing.
    local status=0
    if [ "$core_rc" -eq 5 ] && [ "$plugin_rc" -eq 5 ]; then
        status=1
    else
        [ "$core_rc" -eq 0 ] || [ "$core_rc" -eq 5 ] || status=1
        [ "$plugin_rc" -eq 0 ] || [ "$plugin_rc" -eq 5 ] || status=1
    fi

    echo
    echo "core suite (.venv, exit $core_rc): $(summary_of "$logs/core")"
    echo "plugin suite (/usr/bin/python3 + QGIS, exit $plugin_rc): $(summary_of "$logs/plugin")"
    if [ "$status" -ne 0 ]; then
        log "FAILED"
    fi
    return "$status"
}

cmd_demo() {
    ensure_venv
    if ! "$VPY" -c 'import importlib.util, sys; sys.exit(importlib.util.find_spec("profileshift.commands.main") is None)'; then
        die "the core has no CLI (profileshift.commands.main is missing)"
    fi
    mkdir -p out
    "$VENV/bin/profileshift" demo -o out/demo --overwrite "$@"   # the demo's own folder: rerunnable
}

cmd_zip() {
    "$PYTHON" tools/build_plugin_zip.py "$@"
}

usage() {
    sed -n '2,8p' "$0" | sed 's/^# \{0,1\}//'
}

case "${1:-}" in
    test) shift; cmd_test "$@" ;;
    demo) shift; cmd_demo "$@" ;;
    zip) shift; cmd_zip "$@" ;;
    -h | --help | help) usage ;;
    *) usage >&2; exit 2 ;;
esac
