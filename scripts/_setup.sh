# Shared set-up for scripts/demo, scripts/wb and scripts/test: checks the system, creates .venv,
# installs wallbench. Sourced, not run; leaves the caller's working directory as it was (relative
# paths given to the commands are the caller's). Needs Python >= 3.10 and an offscreen OpenGL (EGL
# or OSMesa) from the system.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

PYTHON="${PYTHON:-python3}"
if ! "$PYTHON" -c 'import sys; sys.exit(sys.version_info < (3, 10))' 2>/dev/null; then
  echo "wallbench needs Python >= 3.10 (set PYTHON=/path/to/python3.x)." >&2
  exit 1
fi

has_lib() { ldconfig -p 2>/dev/null | grep "$1" >/dev/null; }  # (grep -q would SIGPIPE ldconfig under pipefail)
if [ -z "${MUJOCO_GL:-}" ]; then
  if has_lib 'libEGL.so.1' && has_lib 'libEGL_mesa.so.0\|libEGL_nvidia.so.0'; then
    export MUJOCO_GL=egl
  elif has_lib 'libOSMesa.so'; then
    export MUJOCO_GL=osmesa
  else
    cat >&2 <<'MSG'
No offscreen OpenGL found. wallbench renders camera images with MuJoCo through EGL or OSMesa.
On Debian/Ubuntu install one of (as root, or with sudo in front):
  apt-get install -y libegl1 libegl-mesa0 libgl1-mesa-dri    # EGL (Mesa llvmpipe on CPU, or a GPU driver)
  apt-get install -y libosmesa6                              # OSMesa (CPU)
then run this command again (or set MUJOCO_GL yourself). 'wallbench doctor' says which backend works.
MSG
    exit 1
  fi
fi
export MUJOCO_GL

# WALLBENCH_VENV / WALLBENCH_EXTRAS / WALLBENCH_PREINSTALL: another environment (scripts/test-lerobot).
# WALLBENCH_EXTRAS empty: wallbench and its core dependencies only (what scripts/demo and scripts/wb need).
VENV="$ROOT/${WALLBENCH_VENV:-.venv}"
EXTRAS="${WALLBENCH_EXTRAS-dev}"
STAMP="$VENV/.wallbench-installed"
if [ ! -x "$VENV/bin/python" ]; then
  echo "creating $VENV" >&2
  "$PYTHON" -m venv "$VENV"
fi
# (Re)install when pyproject.toml changed since the last install, or these extras are not in yet. The
# stamp holds the pyproject hash and the extras installed with it; the core is in every install.
PROJECT="$( (cat "$ROOT/pyproject.toml"; echo "${WALLBENCH_PREINSTALL:-}") | sha256sum | cut -d' ' -f1)"
HAVE="$(cat "$STAMP" 2>/dev/null || true)"
if [ "${HAVE%% *}" != "$PROJECT" ] || { [ -n "$EXTRAS" ] && [ "${HAVE#* }" != "$EXTRAS" ]; }; then
  echo "installing wallbench${EXTRAS:+ [$EXTRAS]} and its dependencies into $VENV" >&2
  "$VENV/bin/python" -m pip install --quiet --upgrade pip
  if [ -n "${WALLBENCH_PREINSTALL:-}" ]; then
    # shellcheck disable=SC2086  # a list of requirements
    "$VENV/bin/python" -m pip install --quiet $WALLBENCH_PREINSTALL
  fi
  "$VENV/bin/python" -m pip install --quiet -e "$ROOT${EXTRAS:+[$EXTRAS]}"
  if [ -n "$EXTRAS" ]; then
    # The real openpi client, for the interoperability test. Its numpy<2 pin is stale (the client
    # runs on numpy 2), so it goes in without its dependencies; wallbench already brings what it uses.
    "$VENV/bin/python" -m pip install --quiet --no-deps "openpi-client>=0.1.2"
  fi
  echo "$PROJECT $EXTRAS" > "$STAMP"
fi
export PATH="$VENV/bin:$PATH"
