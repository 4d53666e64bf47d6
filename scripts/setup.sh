#!/usr/bin/env bash
# Idempotent setup for a fresh Debian 12/13 machine (run as root, or with sudo available).
# 1. software Vulkan (Mesa lavapipe >= 24.3) unless a GPU Vulkan driver is present;
# 2. Debian's chromium and chromium-driver (the viewer's browser tests drive them through selenium);
# 3. Debian's wordnet-base and wordnet-sense-index (WordNet 3.0 for the `wordnet` task decomposer);
# 4. a virtual environment in .venv with torch==2.13.0 (CPU wheel) and the project.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON=${PYTHON:-python3.11}
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"

have_gpu_vulkan() {
  ls /usr/share/vulkan/icd.d/nvidia_icd.json /etc/vulkan/icd.d/nvidia_icd.json >/dev/null 2>&1
}
mesa_is_recent() {
  local v
  v=$(dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null || true)
  [ -n "$v" ] && dpkg --compare-versions "$v" ge 24.3
}

if ! have_gpu_vulkan && ! mesa_is_recent; then
  echo "setup: installing software Vulkan (Mesa lavapipe)"
  codename=$(. /etc/os-release && echo "${VERSION_CODENAME:-}")
  if [ "$codename" = "bookworm" ]; then
    # Debian 12 ships Mesa 22.3, too old for SAPIEN 3 (needs VK_KHR_external_semaphore_fd).
    echo "deb http://deb.debian.org/debian bookworm-backports main" \
      | $SUDO tee /etc/apt/sources.list.d/bookworm-backports.list >/dev/null
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq -t bookworm-backports \
      mesa-vulkan-drivers libvulkan1 >/dev/null
  else
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq mesa-vulkan-drivers libvulkan1 >/dev/null
  fi
fi

if [ ! -x /usr/bin/chromium ] || [ ! -x /usr/bin/chromedriver ]; then
  echo "setup: installing chromium and chromium-driver (headless browser tests)"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq chromium chromium-driver >/dev/null
fi

if [ ! -f /usr/share/wordnet/data.noun ] || [ ! -f /usr/share/wordnet/index.sense ]; then
  echo "setup: installing wordnet-base and wordnet-sense-index (the wordnet task decomposer)"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq wordnet-base wordnet-sense-index >/dev/null
fi

if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv"
  "$PYTHON" -m venv .venv
fi
PIP=".venv/bin/python -m pip"
$PIP install -q --upgrade pip
# The CPU wheel on disk; a range would pull a multi-GB CUDA build.
$PIP install -q torch==2.13.0
$PIP install -q -e ".[dev]"
# sapien requires opencv-python (GUI build); the project imports cv2 from the headless wheel.
if .venv/bin/python -m pip show opencv-python >/dev/null 2>&1; then
  $PIP uninstall -q -y opencv-python
  $PIP install -q --force-reinstall --no-deps "opencv-python-headless>=4.9"
fi
# WordNet where nltk finds it (.venv/share/nltk_data), with the lexnames table Debian lacks.
.venv/bin/python -m step_plugins.planning.wordnet_data
echo "setup: done ($(.venv/bin/python -c 'import step_framework; print("step-framework", step_framework.__version__)'))"
