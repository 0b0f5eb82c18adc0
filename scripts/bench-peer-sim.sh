#!/usr/bin/env bash
# Peer benchmark for the simulator: the `sim bench` manoeuvre flown by
# gym-pybullet-drones and by our binary, side by side
# (scripts/bench_peer_sim.py). Makes a Python venv OUTSIDE the repo, installs
# the peer into it, builds the release binary, runs the comparison. Not run by CI.
#
# gym-pybullet-drones is not published as a package: the script tries the
# package name first and otherwise installs from a source checkout (the
# reference traces come from commit 90b178a, v2.1.0):
#
#   PEER_SRC=/path/to/gym-pybullet-drones scripts/bench-peer-sim.sh
#   scripts/bench-peer-sim.sh --drones 1 10 100 --seconds 10 --physics pyb
#
# Only what CtrlAviary and DSLPIDControl import is installed (the peer's full
# dependency list pulls in stable-baselines3 and torch, which this does not need).
set -euo pipefail

here="$(cd "$(dirname "$0")/.." && pwd)"
venv="${VENV:-${TMPDIR:-/tmp}/impedancegpt-peer-sim-venv}"
python="${PYTHON:-python3}"

if [ ! -x "$venv/bin/python" ]; then
    echo "creating venv $venv" >&2
    "$python" -m venv "$venv"
fi
pip=("$venv/bin/python" -m pip install --disable-pip-version-check -q)
if ! "$venv/bin/python" -c "import gym_pybullet_drones, pybullet" 2>/dev/null; then
    # pkg_resources (used by the peer) left setuptools in version 81.
    "${pip[@]}" numpy scipy pybullet gymnasium transforms3d pillow "setuptools<81"
    if ! "${pip[@]}" --no-deps gym-pybullet-drones 2>/dev/null; then
        if [ -z "${PEER_SRC:-}" ]; then
            echo "gym-pybullet-drones is not installable by name; set PEER_SRC to a checkout of it" >&2
            exit 2
        fi
        "${pip[@]}" --no-deps "$PEER_SRC"
    fi
fi

cd "$here"
cargo build --release --quiet
exec "$venv/bin/python" scripts/bench_peer_sim.py --binary target/release/impedancegpt "$@"
