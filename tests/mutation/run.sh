#!/usr/bin/env bash
# Mutation testing (mutmut 3) of the controller, metrics, simulation, identification and
# actuator modules; docs/testing.md. Not run in CI: it takes CPU hours.
#
#   tests/mutation/run.sh [--fresh] [--jobs N] [GROUP ...]   # groups: identification actuators
#                                                            # controllers servo simulation engine
#                                                            # (default: all)
#   tests/mutation/run.sh --report [GROUP ...]               # the scores of the last runs
#   tests/mutation/run.sh --show [GROUP ...]                 # diffs of unexplained survivors
#   tests/mutation/run.sh --rerun GROUP [MUTANT ...] [--jobs N]
#                                   # re-test the group's survivors (or the named mutants)
#
# mutmut imports the mutated copy of src/ it writes under build/mutation/GROUP/mutants/. The
# development venv cannot do that: its editable install (scikit-build-core's redirect finder)
# maps `pusupu` to this src/ whatever sys.path says, so every mutant would "survive". Hence a
# venv of its own with the dependencies but without pusupu, and the compiled core built in
# place into src/pusupu/ (gitignored) so that mutmut's copy of src/ carries it.
set -euo pipefail
cd "$(dirname "$0")/../.."
VENV=${PUSUPU_MUTATION_VENV:-.venv-mutation}
PY="$PWD/$VENV/bin/python"

if [ ! -x "$VENV/bin/mutmut" ]; then
    python3 -m venv "$VENV"
    python3 tests/mutation/mutation.py requirements > "$VENV/requirements.txt"
    "$VENV/bin/pip" install -q -r "$VENV/requirements.txt"
fi
if "$PY" -c 'import importlib.util as u, sys; sys.exit(u.find_spec("pusupu") is None)'; then
    echo "error: pusupu is installed in $VENV; mutants would not be imported (pip uninstall -y pusupu)" >&2
    exit 2
fi

so=$(ls src/pusupu/_core.*.so 2>/dev/null | head -n 1 || true)
if [ -z "$so" ] || [ -n "$(find src/core -newer "$so" -type f | head -n 1)" ]; then
    echo "building pusupu._core in place (docs/core.md, plain CMake) ..."
    nice -n 19 cmake -S src/core -B build/mutation-core -G Ninja -DPython_EXECUTABLE="$PY" >/dev/null
    nice -n 19 cmake --build build/mutation-core
    cp build/mutation-core/_core.*.so src/pusupu/
fi

if [ "${1:-}" = "--rerun" ]; then
    shift
    exec nice -n 19 "$PY" tests/mutation/mutation.py rerun "$@"
fi
exec nice -n 19 "$PY" tests/mutation/mutation.py run "$@"
