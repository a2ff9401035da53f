#!/usr/bin/env bash
# Puts the C headers of Python X.Y into BUILD_DIR/python-headers/X.Y (Debian's libpythonX.Y-dev, unpacked with
# dpkg-deb), for a machine that has no Python X.Y with headers: Debian 12 has only 3.11, Debian 13 only 3.13, and
# the add-on needs a _coverbal module for both (native/python/blender_pythons.txt). A module needs the headers
# only, not the interpreter; native/python/pythons.cmake uses this folder when it finds no such Python.
#
# The package comes from the Debian release that ships that Python, through this machine's own apt mirror and
# keyring, with a private apt state below the build folder (the system's apt lists are not touched).
#   scripts/python_headers.sh X.Y [BUILD_DIR]        (default build dir: build)
#   scripts/python_headers.sh --mirror               (prints the mirror it would use and exits)
# COVERBAL_APT_ETC (default /etc/apt) is where the apt sources are read from (the tests give it other layouts).
# SPDX-License-Identifier: GPL-3.0-or-later
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
version="${1:?usage: python_headers.sh X.Y [BUILD_DIR] | --mirror}"
build="${2:-$root/build}"
dest="$build/python-headers/$version"
if [[ "$version" != --mirror && -f "$dest/usr/include/python$version/Python.h" ]]; then
  echo "$dest"; exit 0
fi
# The mirror this machine's apt already uses: deb822 .sources files (Debian 13's default) or one-line entries in
# sources.list and .list files (Debian 12's, and what debootstrap leaves). Only the files that exist are read: a
# missing layout is not an error.
etc="${COVERBAL_APT_ETC:-/etc/apt}"
shopt -s nullglob
deb822=("$etc"/sources.list.d/*.sources)
oneline=("$etc"/sources.list "$etc"/sources.list.d/*.list)
existing=()
for f in "${oneline[@]}"; do [[ -f "$f" ]] && existing+=("$f"); done
shopt -u nullglob
mirror=""
if ((${#deb822[@]})); then
  mirror="$(sed -n 's/^URIs: *\([^ ]*\/debian\)\/\?$/\1/p' "${deb822[@]}" | head -n1)"
fi
if [[ -z "$mirror" ]] && ((${#existing[@]})); then
  mirror="$(sed -n 's/^deb \(\[[^]]*\] \)\?\([^ ]*\/debian\)\/\? .*/\2/p' "${existing[@]}" | head -n1)"
fi
if [[ -z "$mirror" ]]; then
  echo "python_headers: no Debian mirror found in this machine's apt sources (looked for a 'URIs: .../debian' line" \
       "in ${deb822[*]:-no $etc/sources.list.d/*.sources} and a 'deb .../debian SUITE' line in" \
       "${existing[*]:-no sources.list or .list file})" >&2
  exit 1
fi
if [[ "$version" == --mirror ]]; then
  echo "$mirror"; exit 0
fi
case "$version" in  # the Debian release whose default Python is X.Y
  3.11) suite=bookworm ;;
  3.13) suite=trixie ;;
  *) echo "python_headers: no Debian release known to ship Python $version" >&2; exit 1 ;;
esac
keyring=/usr/share/keyrings/debian-archive-keyring.gpg
[[ -f "$keyring" ]] || { echo "python_headers: $keyring missing (apt-get install debian-archive-keyring)" >&2; exit 1; }
arch="$(dpkg --print-architecture)"
state="$build/python-headers/apt-$suite"
mkdir -p "$state/lists/partial" "$state/cache/archives/partial" "$state/debs"
echo "deb [signed-by=$keyring arch=$arch] $mirror $suite main" > "$state/sources.list"
apt_opts=(-o "Dir::Etc::SourceList=$state/sources.list" -o "Dir::Etc::SourceParts=/nonexistent"
          -o "Dir::State::Lists=$state/lists" -o "Dir::Cache=$state/cache" -o "Dir::State::Status=/dev/null"
          -o "APT::Architecture=$arch" -o "Debug::NoLocking=1" -o "APT::Sandbox::User=$(id -un)")
echo "python_headers: Python $version headers from Debian $suite ($mirror)" >&2
apt-get "${apt_opts[@]}" -qq update >&2
(cd "$state/debs" && apt-get "${apt_opts[@]}" -qq download "libpython$version-dev" >&2)
tmp="$(mktemp -d "$build/python-headers/unpack.XXXXXX")"
trap 'rm -rf "$tmp"' EXIT
for deb in "$state/debs"/libpython"$version"-dev_*.deb; do dpkg-deb -x "$deb" "$tmp"; done
[[ -f "$tmp/usr/include/python$version/Python.h" ]] || { echo "python_headers: no Python.h in libpython$version-dev" >&2; exit 1; }
mkdir -p "$dest/usr"
rm -rf "$dest/usr/include"
mv "$tmp/usr/include" "$dest/usr/include"
rm -rf "$state/debs"
echo "$dest"
