#!/usr/bin/env bash
# SPDX-License-Identifier: GPL-3.0-or-later
# Builds the installable add-on zip: addon/coverbal plus the native modules in coverbal/native/, one per Python
# the supported Blenders embed (native/python/blender_pythons.txt: _coverbal.cpython-311-...so for Debian 12's
# Blender 3.4 and Blender 4.2-5.0, _coverbal.cpython-313-...so for 5.1+ and Debian 13's Blender). Python's own
# import picks the module of its ABI, the same way on 3.4 (legacy add-on, bl_info) and on 4.2+ (extension,
# blender_manifest.toml). The build must have every Python of that list (CMake writes what it built to
# native/python_modules.txt); COVERBAL_ALLOW_MISSING_PYTHONS=1 makes a zip without the missing ones.
#
# The shared libraries the module needs apart from glibc (libsndfile and its codecs, FFTW, libsamplerate,
# OpenBLAS with libgfortran, libstdc++, libgcc_s) are copied into coverbal/native/lib/ with
# an $ORIGIN-relative RUNPATH (patchelf), so the zip does not need them installed. Their Debian copyright
# files and a NOTICE.txt (package, version, source package) go alongside. A process that already has a
# library of the same soname loaded (Debian's Blender links most of them) keeps using that one.
# Needs: ldd, patchelf, dpkg (the libraries' licences are looked up in the Debian package database).
#
# usage: scripts/build_addon.sh [BUILD_DIR] [OUTPUT_ZIP]
#   BUILD_DIR   CMake build directory holding native/_coverbal*.so (default: build); built if missing
#   OUTPUT_ZIP  default: BUILD_DIR/coverbal-<version>-linux-x64.zip
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$repo/build}"
build="$(mkdir -p "$build" && cd "$build" && pwd)"
version="$(sed -n 's/^version = "\(.*\)"/\1/p' "$repo/addon/coverbal/blender_manifest.toml")"
out="${2:-$build/coverbal-$version-linux-x64.zip}"
case "$out" in /*) ;; *) out="$PWD/$out" ;; esac

shopt -s nullglob
modules=("$build"/native/_coverbal*.so)
if [ ${#modules[@]} -eq 0 ]; then
  # The way scripts/setup.sh builds: packages, then the headers and pybind11 each Python's module needs (a bare
  # configure skips that step and builds no module), then the build.
  echo "build_addon: no module in $build/native, building it with scripts/setup.sh $build" >&2
  "$repo/scripts/setup.sh" "$build" >&2
  modules=("$build"/native/_coverbal*.so)
fi
if [ ${#modules[@]} -eq 0 ]; then
  echo "build_addon: no _coverbal*.so in $build/native" >&2
  exit 1
fi
missing="$(sed -n 's/^missing *//p' "$build/native/python_modules.txt" 2>/dev/null)"
if [ -n "$missing" ]; then
  msg="build_addon: $build has no _coverbal module for Python ${missing//;/, } (see the CMake warning; scripts/python_headers.sh)"
  if [ "${COVERBAL_ALLOW_MISSING_PYTHONS:-0}" != 1 ]; then
    echo "$msg; the zip would not load in the Blenders embedding it. COVERBAL_ALLOW_MISSING_PYTHONS=1 builds it anyway." >&2
    exit 1
  fi
  echo "$msg; building the zip without it" >&2
fi

stage="$(mktemp -d)"
trap 'rm -rf "$stage"' EXIT
# Copy the package without caches or stray native builds, then add the module (stripped of debug info).
(cd "$repo/addon" && find coverbal -type f ! -path '*/__pycache__/*' ! -name '*.pyc' ! -path 'coverbal/native/*' \
   -print0 | xargs -0 cp --parents -t "$stage")
# The documentation the add-on's preferences open (scripts/repo.py ADDON_DOCS), as coverbal/docs/.
mkdir -p "$stage/coverbal/docs"
docs="$(/usr/bin/python3 -c 'import sys; sys.path.insert(0, sys.argv[1]); import repo; print("\n".join(repo.ADDON_DOCS))' \
          "$repo/scripts")"
while IFS= read -r doc; do
  cp -r "$repo/$doc" "$stage/coverbal/docs/"
done <<<"$docs"
mkdir -p "$stage/coverbal/native"
staged=()
for m in "${modules[@]}"; do
  cp "$m" "$stage/coverbal/native/"
  staged+=("$stage/coverbal/native/$(basename "$m")")
  strip --strip-unneeded "${staged[-1]}" 2>/dev/null || true
done

# ---- bundled shared libraries -------------------------------------------------------------------------
command -v patchelf >/dev/null || { echo "build_addon: patchelf is needed (apt-get install patchelf)" >&2; exit 1; }
libdir="$stage/coverbal/native/lib"
mkdir -p "$libdir/licenses"
notice="$libdir/NOTICE.txt"
{
  echo "Shared libraries bundled with the Coverbal native module (coverbal/native/lib), copied from the"
  echo "Debian packages below; each one's copyright and licence notice is in licenses/<package>.copyright,"
  echo "the full licence texts those files refer to are in licenses/common-licenses/."
  echo "Their source code is the Debian source package of the version given (e.g. from snapshot.debian.org)."
  echo
  printf '%-22s %-26s %-24s %s\n' "library" "package" "version" "source package"
} > "$notice"
# glibc's own libraries stay with the system (they are tied to its dynamic loader).
is_glibc() {
  case "$1" in
    linux-vdso.so.*|ld-linux*.so.*|libc.so.*|libm.so.*|libmvec.so.*|libpthread.so.*|libdl.so.*|librt.so.*| \
    libresolv.so.*|libutil.so.*|libanl.so.*|libnsl.so.*) return 0 ;;
  esac
  return 1
}
deps="$(for m in "${staged[@]}"; do ldd "$m"; done)"
if grep -q "not found" <<<"$deps"; then
  echo "build_addon: the module has unresolved libraries:" >&2; grep "not found" <<<"$deps" >&2; exit 1
fi
declare -A real_of
while read -r soname path; do
  is_glibc "$soname" || real_of["$soname"]="$(readlink -f "$path")"
done < <(awk '$2 == "=>" && $3 ~ /^\// {print $1, $3}' <<<"$deps")
# Owning packages in one dpkg query (usr-merge: a file may be registered under /lib or /usr/lib).
declare -A pkg_of
while IFS= read -r line; do
  pkg="${line%%: /*}"; file="/${line#*: /}"
  pkg_of["$file"]="${pkg%%:*}"; pkg_of["/usr$file"]="${pkg%%:*}"
done < <(dpkg -S "${real_of[@]}" $(for r in "${real_of[@]}"; do echo "${r#/usr}"; done) 2>/dev/null || true)
for soname in $(printf '%s\n' "${!real_of[@]}" | sort); do
  real="${real_of[$soname]}"
  pkg="${pkg_of[$real]:-}"
  copyright="/usr/share/doc/$pkg/copyright"
  if [ -z "$pkg" ] || [ ! -f "$copyright" ]; then
    echo "build_addon: no Debian package/copyright file found for $soname ($real); not bundling without a licence" >&2
    exit 1
  fi
  cp -L "$real" "$libdir/$soname"
  chmod 0644 "$libdir/$soname"
  patchelf --set-rpath '$ORIGIN' "$libdir/$soname"
  cp -L "$copyright" "$libdir/licenses/$pkg.copyright"
  printf '%-22s %-26s %-24s %s\n' "$soname" "$pkg" "$(dpkg-query -W -f='${Version}\n' "$pkg" | head -n1)" \
    "$(dpkg-query -W -f='${source:Package} ${source:Version}\n' "$pkg" | head -n1)" >> "$notice"
done
# Licence texts the copyright files refer to instead of quoting them.
mkdir -p "$libdir/licenses/common-licenses"
for name in $(grep -ho '/usr/share/common-licenses/[A-Za-z0-9.+_-]*' "$libdir"/licenses/*.copyright | sed 's/\.$//' | sort -u); do
  [ -f "$name" ] && cp -L "$name" "$libdir/licenses/common-licenses/"
done
for m in "${staged[@]}"; do patchelf --set-rpath '$ORIGIN/lib' "$m"; done
# The newest glibc symbol version anything in native/ needs: the oldest glibc the zip runs on.
glibc="$(objdump -T "${staged[@]}" "$libdir"/*.so* | grep -o 'GLIBC_[0-9.]*' | sort -uV | tail -n1)"
isa="$(sed -n 's/^COVERBAL_ISA:STRING=//p' "$build/CMakeCache.txt" 2>/dev/null)"
{ echo; echo "Requires glibc >= ${glibc#GLIBC_} and an x86-64 CPU (module built for: ${isa:-unknown})."; } >> "$notice"
# Licence alongside the code (GPL-3.0-or-later requires it to travel with the binary).
[ -f "$repo/LICENSE" ] && cp "$repo/LICENSE" "$stage/coverbal/LICENSE"

rm -f "$out"
mkdir -p "$(dirname "$out")"
(cd "$stage" && /usr/bin/python3 - "$out" <<'PY'
import os, sys, zipfile
out = sys.argv[1]
with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
    for root, dirs, files in os.walk("coverbal"):
        dirs.sort()
        # The folder's own entry too: Blender's Install (overwrite) removes an older copy by the zip's top-level
        # entries, so without "coverbal/" the old version's files would stay next to the new ones.
        z.write(root)
        for f in sorted(files):
            z.write(os.path.join(root, f))
PY
)
echo "$out"
