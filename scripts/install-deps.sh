#!/usr/bin/env bash
# Installs the Debian 12 packages discflight needs. Idempotent: does nothing when all are present.
set -euo pipefail
pkgs=(cmake g++ make pkg-config
      libeigen3-dev libsundials-dev libceres-dev libopencv-dev
      libcli11-dev libgtest-dev nlohmann-json3-dev
      libavformat-dev libavcodec-dev libavutil-dev  # tracking/ffmpeg_source.cc (16-bit grey video)
      gnuplot-nox ffmpeg clang-format
      python3-dev pybind11-dev python3-numpy python3-pytest python3-pandas python3-matplotlib
      clang libclang-rt-14-dev)  # libFuzzer and the sanitizers for scripts/fuzz.sh
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#pkgs[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
