#!/usr/bin/env bash
# The project's one full test command. Run from anywhere:
#
#   scripts/test.sh [--quick] [--no-python] [--no-rust] [--no-speedup] [--recreate-venv] [--venv-only]
#
# Steps, in order, each announced and timed; the first failure stops the run
# with that step's exit code:
#   1. cargo fmt --all --check
#   2. cargo clippy --all-targets -- -D warnings         (skipped by --quick)
#   3. cargo test --all-targets, then cargo test --doc   (--locked if Cargo.lock exists)
#   4. Python venv at .venv from scripts/requirements-test.txt, and one at
#      .venv-mavsdk3 from scripts/requirements-mavsdk3.txt (MAVSDK-Python 3,
#      the gRPC API, for tests/python/test_mavsdk3.py); each reinstalled
#      only when its file or the interpreter changes. The client package
#      (scripts/pyproject.toml: morphwing_client) is installed editable
#      into .venv
#   5. cargo build --bin morphwing, then pytest tests/python with real
#      MAVSDK / pymavlink / MAVProxy clients against it   (skipped if no tests)
#   6. the same client suite again with every vehicle that does not choose
#      its own pacing at --speedup 50 (MORPHWING_TEST_SPEEDUP=50)
#                                                (skipped by --no-speedup)
#
# Options:
#   --quick          skip clippy (fmt + tests only)
#   --no-speedup     skip step 6
#   --no-python      skip steps 4-6
#   --no-rust        skip steps 1-3 (only the Python steps)
#   --recreate-venv  delete .venv and build it again
#   --venv-only      only the client venvs for the example scripts: .venv with
#                    scripts/requirements-client.txt (pymavlink, mavsdk, the
#                    client; the tests add the rest to it later) and .venv-mavsdk3
#   -h, --help       this text
# Environment:
#   PYTHON           interpreter for the venv (default: python3.11, else python3)
#   CI=true          non-interactive, no colours (set by CI)
#   SPEEDUP_PASS     speed-up of step 6 (default 50)
#   MORPHWING_BIN    vehicle binary for the client tests (default: the
#                    target/debug/morphwing that step 3 built, else built
#                    by cargo build; optimised by the dev/test profiles)
set -euo pipefail

usage() { sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "${BASH_SOURCE[0]}"; }

QUICK=0 NO_PYTHON=0 NO_RUST=0 RECREATE_VENV=0 NO_SPEEDUP=0 VENV_ONLY=0
while (($#)); do
    case $1 in
        --quick) QUICK=1 ;;
        --no-python) NO_PYTHON=1 ;;
        --no-rust) NO_RUST=1 ;;
        --no-speedup) NO_SPEEDUP=1 ;;
        --recreate-venv) RECREATE_VENV=1 ;;
        --venv-only) VENV_ONLY=1 NO_RUST=1 ;;
        -h | --help) usage; exit 0 ;;
        *) echo "scripts/test.sh: unknown option: $1 (see --help)" >&2; exit 2 ;;
    esac
    shift
done

# Repo root = parent of this script's directory, whatever the caller's cwd.
ROOT=$(cd -P "$(dirname "$(readlink -f "${BASH_SOURCE[0]}")")/.." && pwd)
cd "$ROOT"

if [[ ${CI:-} == true || ! -t 1 ]]; then
    export CARGO_TERM_COLOR=never
    export PIP_NO_INPUT=1 PIP_PROGRESS_BAR=off
fi
export PIP_DISABLE_PIP_VERSION_CHECK=1

REQ=scripts/requirements-test.txt
VENV=.venv
if ((VENV_ONLY)); then REQ=scripts/requirements-client.txt; fi
REQ3=scripts/requirements-mavsdk3.txt
VENV3=.venv-mavsdk3
PY_TEST_DIR=tests/python

LOCKED=()
[[ -f Cargo.lock ]] && LOCKED=(--locked)

# ---- step bookkeeping -------------------------------------------------------
now() { echo "${EPOCHREALTIME:-$(date +%s.%N)}"; }
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }'; }

T_ALL=$(now)
STEP_NAME="" STEP_T0="" STEP_NO=0
SUMMARY=()

step() { # step "title": announce and start the clock
    STEP_NO=$((STEP_NO + 1))
    STEP_NAME=$1
    STEP_T0=$(now)
    printf '\n==> [%d] %s\n' "$STEP_NO" "$STEP_NAME"
}
step_done() { # step_done [status]
    local status=${1:-ok} dt
    dt=$(since "$STEP_T0")
    printf '<== [%d] %s: %s (%s s)\n' "$STEP_NO" "$STEP_NAME" "$status" "$dt"
    SUMMARY+=("$(printf '%-8s %7s s  %s' "$status" "$dt" "$STEP_NAME")")
    STEP_NAME=""
}
skip() { # skip "title" "reason"
    STEP_NO=$((STEP_NO + 1))
    printf '\n==> [%d] %s: skipped (%s)\n' "$STEP_NO" "$1" "$2"
    SUMMARY+=("$(printf '%-8s %7s    %s (%s)' skipped - "$1" "$2")")
}
on_exit() {
    local rc=$?
    if [[ -n $STEP_NAME ]]; then
        local dt
        dt=$(since "$STEP_T0")
        printf '<== [%d] %s: FAILED, exit %d (%s s)\n' "$STEP_NO" "$STEP_NAME" "$rc" "$dt"
        SUMMARY+=("$(printf '%-8s %7s s  %s' FAILED "$dt" "$STEP_NAME")")
    fi
    if ((${#SUMMARY[@]})); then
        printf '\n==== scripts/test.sh summary ====\n'
        printf '%s\n' "${SUMMARY[@]}"
        printf 'total %s s: %s\n' "$(since "$T_ALL")" "$( ((rc == 0)) && echo OK || echo "FAILED (exit $rc)")"
    fi
    exit "$rc"
}
trap on_exit EXIT

# ---- Rust -------------------------------------------------------------------
if ((NO_RUST)); then
    skip "cargo fmt / clippy / test" "--no-rust"
else
    step "cargo fmt --all --check"
    cargo fmt --all --check
    step_done

    if ((QUICK)); then
        skip "cargo clippy --all-targets -- -D warnings" "--quick"
    else
        step "cargo clippy --all-targets ${LOCKED[*]:-} -- -D warnings"
        cargo clippy --all-targets ${LOCKED[@]+"${LOCKED[@]}"} -- -D warnings
        step_done
    fi

    step "cargo test --all-targets ${LOCKED[*]:-} + cargo test --doc"
    cargo test --all-targets ${LOCKED[@]+"${LOCKED[@]}"}
    if [[ -f src/lib.rs ]]; then
        cargo test --doc ${LOCKED[@]+"${LOCKED[@]}"}
    fi
    step_done
    # cargo test has just built the binary for the integration tests: the
    # client tests fly that one (no second build).
    if [[ -z ${MORPHWING_BIN:-} && -x target/debug/morphwing ]]; then
        export MORPHWING_BIN=$ROOT/target/debug/morphwing
    fi
fi

# ---- Python -----------------------------------------------------------------
pick_python() {
    if [[ -n ${PYTHON:-} ]]; then
        echo "$PYTHON"
    elif command -v python3.11 >/dev/null 2>&1 && python3.11 -c '' >/dev/null 2>&1; then
        echo python3.11
    else
        echo python3
    fi
}

py_version() { "$1" -c 'import sys; print("%d.%d.%d" % sys.version_info[:3])'; }

setup_venv() { # setup_venv VENV REQUIREMENTS [EDITABLE_PROJECT_DIR]
    local VENV=$1 REQ=$2 EDITABLE=${3:-} py want have="" hash
    local STAMP=$VENV/.requirements.sha256
    py=$(pick_python)
    want=$(py_version "$py") || { echo "error: cannot run Python interpreter '$py'" >&2; return 1; }
    [[ $want == 3.11.* ]] || echo "warning: $py is Python $want; $REQ is pinned for CPython 3.11" >&2

    if [[ -x $VENV/bin/python ]]; then
        have=$(py_version "$VENV/bin/python" 2>/dev/null) || have=""
    fi
    if ((RECREATE_VENV)) || [[ $have != "$want" ]]; then
        if [[ -e $VENV ]]; then
            if ((RECREATE_VENV)); then
                echo "removing $VENV (--recreate-venv)"
            else
                echo "removing $VENV (its python is '${have:-missing or broken}', want $want)"
            fi
            rm -rf "$VENV"
        fi
        echo "creating $VENV with $py ($want)"
        "$py" -m venv "$VENV"
    else
        echo "reusing $VENV (python $have)"
    fi

    hash=$({
        sha256sum "$REQ"
        # ... and the files it includes (-r FILE, relative to it).
        sed -n 's/^-r[[:space:]]*//p' "$REQ" | while read -r inc; do
            sha256sum "$(dirname "$REQ")/$inc"
        done
        echo "python $want"
        if [[ -n $EDITABLE ]]; then sha256sum "$EDITABLE/pyproject.toml"; echo "at $ROOT"; fi
    } | sha256sum | cut -d' ' -f1)
    if [[ -f $STAMP && $(<"$STAMP") == "$hash" ]]; then
        echo "$REQ unchanged since last install: not reinstalling"
        return 0
    fi
    rm -f "$STAMP"
    echo "pip install -q -r $REQ"
    local t0
    t0=$(now)
    "$VENV/bin/python" -m pip install -q -r "$REQ"
    if [[ -n $EDITABLE ]]; then
        echo "pip install -q -e $EDITABLE"
        "$VENV/bin/python" -m pip install -q -e "$EDITABLE"
    fi
    echo "$hash" >"$STAMP"
    echo "installed in $(since "$t0") s"
}

has_python_tests() {
    [[ -d $PY_TEST_DIR ]] &&
        [[ -n $(find "$PY_TEST_DIR" -type f \( -name 'test_*.py' -o -name '*_test.py' \) -print -quit) ]]
}

if ((NO_PYTHON)); then
    skip "python venv ($VENV)" "--no-python"
    skip "pytest $PY_TEST_DIR" "--no-python"
    skip "pytest $PY_TEST_DIR at speed-up" "--no-python"
else
    step "python venv ($VENV) from $REQ"
    setup_venv "$VENV" "$REQ" scripts
    step_done
    # MAVSDK-Python 3 (the gRPC API) cannot share a venv with MAVSDK 4:
    # its own, for tests/python/test_mavsdk3.py.
    step "python venv ($VENV3) from $REQ3"
    setup_venv "$VENV3" "$REQ3"
    step_done
    export MORPHWING_MAVSDK3_PYTHON=$ROOT/$VENV3/bin/python
    if ((VENV_ONLY)); then
        echo "client venv ready: $VENV/bin/python scripts/npas_scroll_pymavlink.py --help"
        exit 0
    fi

    if ! has_python_tests; then
        skip "pytest $PY_TEST_DIR" "no test_*.py / *_test.py files there yet"
    else
        if [[ -z ${MORPHWING_BIN:-} ]]; then
            step "cargo build --bin morphwing (the vehicle the client tests fly)"
            cargo build ${LOCKED[@]+"${LOCKED[@]}"} --bin morphwing
            step_done
            export MORPHWING_BIN=$ROOT/target/debug/morphwing
        fi
        step "pytest $PY_TEST_DIR (MORPHWING_BIN=$MORPHWING_BIN)"
        rc=0
        env -u MORPHWING_TEST_SPEEDUP "$VENV/bin/python" -m pytest "$PY_TEST_DIR" -ra || rc=$?
        if ((rc == 5)); then
            echo "pytest collected no tests in $PY_TEST_DIR: treated as skipped"
            step_done "skipped"
        elif ((rc != 0)); then
            exit "$rc"
        else
            step_done
            K=${SPEEDUP_PASS:-50}
            if ((NO_SPEEDUP)); then
                skip "pytest $PY_TEST_DIR at --speedup $K" "--no-speedup"
            else
                step "pytest $PY_TEST_DIR at --speedup $K (MORPHWING_TEST_SPEEDUP=$K)"
                MORPHWING_TEST_SPEEDUP=$K "$VENV/bin/python" -m pytest "$PY_TEST_DIR" -ra
                step_done
            fi
        fi
    fi
fi
