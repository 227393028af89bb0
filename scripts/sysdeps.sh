#!/usr/bin/env bash
# Debian libraries that the gmsh and VTK wheels load (GL, GLU, X client libs, fontconfig,
# OpenMP) and that VTK needs to render offscreen through EGL (Mesa).  Installs what is
# missing when we are root with apt-get; otherwise says what to install and carries on.
set -u
pkgs=(libglu1-mesa libgl1 libegl1 libgl1-mesa-dri libegl-mesa0 libxrender1 libxcursor1 libxft2
      libxinerama1 libxext6 libx11-6 libfontconfig1 libgomp1)
command -v dpkg-query >/dev/null 2>&1 || exit 0
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
  echo "installing system libraries: ${missing[*]}"
  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}") \
    >/dev/null 2>&1 || echo "warning: could not install ${missing[*]}; gmsh/VTK may fail to load" >&2
else
  echo "warning: missing system libraries ${missing[*]} (apt-get install them as root)" >&2
fi
exit 0
