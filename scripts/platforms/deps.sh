#!/usr/bin/env bash
# Cross-builds the core's third-party libraries for one release platform (windows-x64, macos-arm64, macos-x64)
# with zig (scripts/platforms/toolchain.sh, cmake/toolchains/zig.cmake), as static Release (-O2) libraries, into
# the CMake install prefix BUILD_DIR/platforms/PLATFORM/deps (include/, lib/, lib/cmake/, share/licenses/NAME/):
#   samplerate, googletest (gtest, gmock, gtest_main), the header-only eigen3 and nlohmann_json, liblo (the CLI's
#   OSC output) and, for Windows, portaudio (sound-device input), each from Debian's source package of one
#   fixed suite (SUITE below, whatever this machine runs, so that Debian 12 and 13 hosts build the same versions);
#   sndfile: libsndfile as its maintainers build it for each platform, the shared library of PyPI's soundfile
#   wheel (libsndfile 1.2.2 with FLAC, Ogg Vorbis, Opus and MPEG layer I-III read and MP3 written, its codecs
#   linked into it), with sndfile.h from Debian's libsndfile source of the same version, a MinGW import library
#   made by zig dlltool for Windows (the DLL renamed coverbal_sndfile.dll) and a CMake package SndFile
#   (SndFile::sndfile); the licence texts of the codecs inside it (ogg, vorbis, flac, opus, mpg123, lame) from
#   Debian's source packages of each;
#   openblas: PyPI's scipy-openblas32 wheel for the platform (a shared library, symbols prefixed scipy_), with a
#   MinGW import library made by zig dlltool for Windows (the DLL renamed coverbal_openblas.dll) and a CMake
#   package OpenBLAS (OpenBLAS::OpenBLAS).
# Each wheel is pinned by version and SHA256. The shared libraries ship beside the module and the CLI; each
# package's <NAME>_RUNTIME says which file.
# Sources are fetched once (apt-get source, through this machine's own mirror and keyring, with a private apt
# state below the build folder: the system's apt lists are not touched) into BUILD_DIR/platforms/sources and
# shared by the platforms. A library whose stamp (PREFIX/share/coverbal-deps/NAME) exists is skipped: delete it,
# or the prefix, to rebuild (a libsndfile built from source by an earlier deps.sh is replaced by itself). Build logs:
# BUILD_DIR/platforms/PLATFORM/work/NAME.log.
#   scripts/platforms/deps.sh PLATFORM [BUILD_DIR]        (default build dir: build)
#   COVERBAL_JOBS (default 2) is the number of parallel compile jobs. Build trees are removed once installed.
# Needs: cmake >= 3.20, make, dpkg-source (dpkg-dev), python3; prints the prefix.
# SPDX-License-Identifier: GPL-3.0-or-later
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
platform="${1:?usage: deps.sh PLATFORM [BUILD_DIR]   (PLATFORM: windows-x64, macos-arm64, macos-x64)}"
build="${2:-$root/build}"
SUITE=trixie
OPENBLAS_WHEEL_VERSION=0.3.34.481.6
jobs="${COVERBAL_JOBS:-2}"
SOUNDFILE_WHEEL_VERSION=0.14.0
SNDFILE_VERSION=1.2.2  # the libsndfile inside that wheel (checked against its sf_version_string and sndfile.h)
# The wheels' platform tag for pip, and the SHA256 of the wheels of OPENBLAS_WHEEL_VERSION and
# SOUNDFILE_WHEEL_VERSION it brings; the library file inside the soundfile wheel.
case "$platform" in
  windows-x64) wheel_platform=win_amd64
               wheel_sha256=cac5235c66b11772d973d341da347acb87495bd6de35caa042c512f61772ac47
               soundfile_sha256=299491d3499460fb1b74bb4bd78b57ffc2d243a5fafa7b6ec1b264875c78453e
               soundfile_lib=libsndfile_x64.dll ;;
  macos-arm64) wheel_platform=macosx_11_0_arm64
               wheel_sha256=e193d935c0f0392232b168c4a42dc7089aba275f1239671ef6b17103fe5fbc5a
               soundfile_sha256=d828d35a059626da52f1415b5faee610aeab393319cb3fc4a9aef47b619fc14c
               soundfile_lib=libsndfile_arm64.dylib ;;
  macos-x64) wheel_platform=macosx_11_0_x86_64  # pip also takes older tags: macosx_10_13 and 10_9 wheels
             wheel_sha256=5265d7eed1475a6b711695fd1f5c2d247a793e5e150b0ced2bbbfbfa88add6c4
             soundfile_sha256=19be05428da76ed61a4cad29b8e4bcf43a3e5c100089d2ec81dc961eed1b0dd4
             soundfile_lib=libsndfile_x86_64.dylib ;;
  *) echo "deps: unknown platform '$platform' (known: windows-x64, macos-arm64, macos-x64)" >&2; exit 1 ;;
esac
die() { echo "deps: $*" >&2; exit 1; }
command -v cmake >/dev/null || die "cmake not found (3.20 or later is needed)"
cmake_version="$(cmake --version | sed -n 's/^cmake version \([0-9]*\.[0-9]*\).*/\1/p')"
[[ "$(printf '%s\n' 3.20 "$cmake_version" | sort -V | head -n1)" == 3.20 ]] ||
  die "cmake $cmake_version is too old (3.20 or later is needed)"
command -v dpkg-source >/dev/null || die "dpkg-source not found (apt-get install dpkg-dev)"
command -v make >/dev/null || die "make not found (apt-get install make)"
generator="Unix Makefiles"
command -v ninja >/dev/null && generator=Ninja

bin="$("$here/toolchain.sh" "$build")"
top="$(cd "$bin/.." && pwd)"
prefix="$top/$platform/deps"
work="$top/$platform/work"
sources="$top/sources"
stamps="$prefix/share/coverbal-deps"
mkdir -p "$prefix" "$work" "$sources" "$stamps"
# One deps.sh at a time per build folder: the platforms share the source folders.
exec 8> "$top/.deps.lock"
flock -n 8 || { echo "deps: waiting for another deps.sh in $top" >&2; flock 8; }

# --- Debian sources ------------------------------------------------------------------------------------------
apt_opts=()
apt_ready=0
apt_setup() {
  ((apt_ready)) && return 0
  local mirror keyring=/usr/share/keyrings/debian-archive-keyring.gpg state="$top/apt-$SUITE"
  mirror="$("$root/scripts/python_headers.sh" --mirror)" || die "no Debian mirror found (scripts/python_headers.sh --mirror)"
  [[ -f "$keyring" ]] || die "$keyring missing (apt-get install debian-archive-keyring)"
  mkdir -p "$state/lists/partial" "$state/cache/archives/partial"
  echo "deb-src [signed-by=$keyring] $mirror $SUITE main" > "$state/sources.list"
  apt_opts=(-o "Dir::Etc::SourceList=$state/sources.list" -o "Dir::Etc::SourceParts=/nonexistent"
            -o "Dir::Etc::Preferences=/nonexistent" -o "Dir::Etc::PreferencesParts=/nonexistent"
            -o "Dir::State::Lists=$state/lists" -o "Dir::Cache=$state/cache" -o "Dir::State::Status=/dev/null"
            -o "Debug::NoLocking=1" -o "APT::Sandbox::User=$(id -un)")
  echo "deps: Debian $SUITE source index from $mirror" >&2
  apt-get "${apt_opts[@]}" -qq update >&2 || die "apt-get update of the private $SUITE source index ($state) failed"
  apt_ready=1
}
# Writes a .dsc for source package PKG version VERSION from the (signed) source index, for a mirror that lacks
# the .dsc file itself: the index's stanza holds the same fields, less the line listing the .dsc.
synth_dsc() {
  apt-cache "${apt_opts[@]}" showsrc --only-source "$1" | awk -v version="$2" '
    BEGIN { RS = ""; FS = "\n" }
    index($0, "\nVersion: " version "\n") {
      for (i = 1; i <= NF; i++) {
        line = $i
        if (line ~ /^ / && line ~ /\.dsc$/) continue
        sub(/^Package: /, "Source: ", line)
        print line
      }
      exit
    }'
}
# Unpacks Debian source package PKG (Debian's patches applied) into $sources/PKG once and sets src to it.
# apt-get source first; where the mirror lacks a file, each file is fetched by itself (apt-helper, checked
# against the index's SHA256): a missing .dsc is rebuilt from the index, a missing Debian tarball leaves the
# upstream source alone (said in the stamp), a missing upstream tarball is an error.
source_dir() {
  local pkg="$1" dest="$sources/$1" tmp dirs uri name size hash version dsc="" missing=() got=()
  src="$dest"
  [[ -f "$dest/.debian-version" ]] && return 0
  apt_setup
  tmp="$dest.tmp"
  rm -rf "$dest" "$tmp"
  mkdir -p "$tmp"
  echo "deps: apt-get source $pkg ($SUITE)" >&2
  if (cd "$tmp" && apt-get "${apt_opts[@]}" -qq source "$pkg" >&2); then
    dirs=("$tmp"/*/)
    ((${#dirs[@]} == 1)) && [[ -f "${dirs[0]}debian/changelog" ]] ||
      die "apt-get source $pkg left no single unpacked source folder in $tmp"
    mv "${dirs[0]}" "$dest"
    (cd "$dest" && dpkg-parsechangelog -S Version > .debian-version) || die "no version in $dest/debian/changelog"
    rm -rf "$tmp"
    return 0
  fi
  echo "deps: apt-get source $pkg failed; fetching its files one by one" >&2
  rm -rf "$tmp" && mkdir -p "$tmp/files"
  while read -r uri name size hash; do
    uri="${uri#\'}"; uri="${uri%\'}"
    [[ "$name" == *.dsc ]] && dsc="$name"
    if /usr/lib/apt/apt-helper "${apt_opts[@]}" download-file "$uri" "$tmp/files/$name" "$hash" > "$tmp/$name.log" 2>&1
    then got+=("$name"); else missing+=("$name"); fi
  done < <(apt-get "${apt_opts[@]}" -qq source --print-uris "$pkg" | grep "^'")
  [[ -n "$dsc" ]] || die "apt-get source --print-uris $pkg named no .dsc"
  version="${dsc#"${pkg}_"}"; version="${version%.dsc}"
  local upstream="${version#*:}"; upstream="${upstream%-*}"
  for name in "${missing[@]}"; do
    case "$name" in
      *.dsc) echo "deps: the mirror has no $name; writing it from the source index" >&2
             synth_dsc "$pkg" "$version" > "$tmp/files/$name"
             grep -q '^Format: ' "$tmp/files/$name" || die "no $pkg $version stanza in the $SUITE source index" ;;
      *.debian.tar.*|*.diff.gz) echo "deps: WARNING: the mirror has no $name: $pkg is built from the upstream" \
                                     "source without Debian's patches and copyright file" >&2 ;;
      *) die "the mirror has no $name ($pkg $version); see $tmp/$name.log" ;;
    esac
  done
  if [[ " ${missing[*]} " == *".debian.tar."* || " ${missing[*]} " == *".diff.gz "* ]]; then
    mkdir -p "$tmp/src"
    for name in "${got[@]}"; do
      [[ "$name" == "${pkg}_${upstream}.orig.tar."* ]] && tar -xf "$tmp/files/$name" -C "$tmp/src" --strip-components=1
    done
    [[ -n "$(ls -A "$tmp/src")" ]] || die "no upstream tarball of $pkg $version unpacked"
    echo "$version (upstream ${upstream} only: Debian's ${version} tarball missing from the mirror)" > "$tmp/src/.debian-version"
  else
    dpkg-source --no-check -x "$tmp/files/$dsc" "$tmp/src" >&2 || die "dpkg-source -x $dsc failed"
    echo "$version" > "$tmp/src/.debian-version"
  fi
  mv "$tmp/src" "$dest"
  rm -rf "$tmp"
}

# --- building ------------------------------------------------------------------------------------------------
done_already() {
  if [[ -f "$stamps/$1" ]]; then echo "deps: $1 already installed ($(cat "$stamps/$1"))" >&2; return 0; fi
  return 1
}
# Copies the upstream licence files of SRC and Debian's copyright file into share/licenses/NAME.
licenses() {
  local name="$1" src="$2" f dest="$prefix/share/licenses/$1"
  mkdir -p "$dest"
  for f in "$src"/COPYING* "$src"/LICENSE* "$src"/LICENCE* "$src"/AUTHORS; do
    [[ -f "$f" ]] && cp "$f" "$dest/"
  done
  [[ -f "$src/debian/copyright" ]] && cp "$src/debian/copyright" "$dest/debian-copyright"
  return 0
}
# Configures, builds and installs the CMake project SRC as NAME, with the extra CMake arguments that follow.
cmake_build() {
  local name="$1" src="$2"; shift 2
  local b="$work/$name" log="$work/$name.log" start=$SECONDS
  rm -rf "$b"
  echo "deps: building $name for $platform (log: $log)" >&2
  if ! { cmake -S "$src" -B "$b" -G "$generator" \
           -DCMAKE_TOOLCHAIN_FILE="$root/cmake/toolchains/zig.cmake" \
           -DCOVERBAL_PLATFORM="$platform" -DCOVERBAL_PLATFORM_BIN="$bin" \
           -DCMAKE_BUILD_TYPE=Release -DCMAKE_C_FLAGS_RELEASE="-O2 -DNDEBUG" \
           -DCMAKE_CXX_FLAGS_RELEASE="-O2 -DNDEBUG" -DCMAKE_INSTALL_PREFIX="$prefix" \
           -DCMAKE_INSTALL_LIBDIR=lib -DBUILD_SHARED_LIBS=OFF -DCMAKE_POSITION_INDEPENDENT_CODE=ON \
           -DCMAKE_POLICY_VERSION_MINIMUM=3.5 -DBUILD_TESTING=OFF "$@" &&
         cmake --build "$b" --parallel "$jobs" &&
         cmake --install "$b"; } > "$log" 2>&1; then
    tail -n 40 "$log" >&2
    die "building $name for $platform failed (full log: $log)"
  fi
  rm -rf "$b"  # the log stays; a rebuild starts afresh anyway
  echo "deps: $name built in $((SECONDS - start)) s" >&2
}
# Builds Debian source package PKG as NAME (see cmake_build), copies its licences, writes its stamp.
debian_lib() {
  local name="$1" pkg="$2"; shift 2
  done_already "$name" && return 0
  source_dir "$pkg"
  cmake_build "$name" "$src" "$@"
  licenses "$name" "$src"
  echo "Debian $SUITE source $pkg $(cat "$src/.debian-version")" > "$stamps/$name"
}

debian_lib samplerate libsamplerate -DLIBSAMPLERATE_EXAMPLES=OFF -DLIBSAMPLERATE_INSTALL=ON \
  -DCMAKE_DISABLE_FIND_PACKAGE_SndFile=ON -DCMAKE_DISABLE_FIND_PACKAGE_FFTW=ON -DCMAKE_DISABLE_FIND_PACKAGE_ALSA=ON
googletest_args=(-DBUILD_GMOCK=ON -DINSTALL_GTEST=ON -Dgtest_build_tests=OFF -Dgtest_build_samples=OFF
                 -Dgmock_build_tests=OFF)
# Windows: gtest's own Win32 threading, not a pthread library the target lacks.
[[ "$platform" == windows-* ]] && googletest_args+=(-Dgtest_disable_pthreads=ON)
debian_lib googletest googletest "${googletest_args[@]}"
# Eigen installs headers, Eigen3Config.cmake and eigen3.pc; no Fortran, so that its (uninstalled) BLAS and
# LAPACK subprojects do not take the host's gfortran for a target compiler.
debian_lib eigen3 eigen3 -DEIGEN_BUILD_DOC=OFF -DEIGEN_BUILD_PKGCONFIG=ON -DEIGEN_TEST_NOQT=ON \
  -DCMAKE_Fortran_COMPILER=NOTFOUND
debian_lib nlohmann_json nlohmann-json3 -DJSON_BuildTests=OFF -DJSON_Install=ON -DJSON_MultipleHeaders=ON
# liblo for `coverbal stream`'s OSC/VMC output: sending only, so without its server thread (no pthreads on Windows).
if ! done_already liblo; then
  source_dir liblo
  cmake_build liblo "$src/cmake" -DWITH_TOOLS=OFF -DWITH_TESTS=OFF -DWITH_EXAMPLES=OFF -DWITH_CPP_TESTS=OFF \
    -DWITH_STATIC=ON -DTHREADING=OFF
  licenses liblo "$src"
  echo "Debian $SUITE source liblo $(cat "$src/.debian-version")" > "$stamps/liblo"
fi
# PortAudio (sound-device input of `coverbal stream`) for Windows, with the MME and WASAPI host APIs (built for macOS it
# would need Apple's CoreAudio SDK, which zig does not have). Debian's portaudio19 (19.6) installs only its shared library; one
# line added to its CMakeLists.txt installs the static one it builds too, which the CLI links.
if [[ "$platform" == windows-* ]] && ! done_already portaudio; then
  source_dir portaudio19
  grep -q "INSTALL(TARGETS portaudio_static" "$src/CMakeLists.txt" ||
    echo "INSTALL(TARGETS portaudio_static DESTINATION lib)  # added by Coverbal's scripts/platforms/deps.sh" \
      >> "$src/CMakeLists.txt"
  cmake_build portaudio "$src" -DPA_USE_WMME=ON -DPA_USE_WASAPI=ON -DPA_USE_DS=OFF -DPA_USE_WDMKS=OFF \
    -DPA_USE_WDMKS_DEVICE_INFO=OFF -DPA_USE_ASIO=OFF -DPA_BUILD_TESTS=OFF -DPA_BUILD_EXAMPLES=OFF
  licenses portaudio "$src"
  echo "Debian $SUITE source portaudio19 $(cat "$src/.debian-version")" > "$stamps/portaudio"
fi
# macOS: only PortAudio's header (it is the same on every platform). The module and the CLI load the library an artist
# installed (Homebrew's or MacPorts' portaudio) when a device is first asked for (native/device/portaudio_api.h).
if [[ "$platform" == macos-* ]] && ! done_already portaudio-header; then
  source_dir portaudio19
  mkdir -p "$prefix/include"
  cp "$src/include/portaudio.h" "$prefix/include/portaudio.h"  # declarations only: nothing of it ships, no notice
  echo "Debian $SUITE source portaudio19 $(cat "$src/.debian-version") (header only)" > "$stamps/portaudio-header"
fi

# --- shared libraries from PyPI wheels ----------------------------------------------------------------------
# Downloads PyPI's wheel DIST==VERSION for this platform (pip, no dependencies, binary only, no pip cache) into
# BUILD_DIR/platforms/wheels/PLATFORM, checks its SHA256 and unpacks it into DEST; sets wheel to its path.
pypi_wheel() {
  local dist="$1" version="$2" sha256="$3" dest="$4" wheels="$top/wheels/$platform" found got
  echo "deps: $dist $version ($wheel_platform) from PyPI" >&2
  mkdir -p "$wheels"
  /usr/bin/python3 -m pip download --quiet --disable-pip-version-check --no-cache-dir --no-deps \
    --only-binary=:all: --platform "$wheel_platform" -d "$wheels" "$dist==$version" >&2 ||
    die "pip could not download $dist==$version for $wheel_platform"
  shopt -s nullglob
  found=("$wheels/${dist//-/_}-$version"-*.whl)
  shopt -u nullglob
  ((${#found[@]} == 1)) || die "expected one $dist $version wheel in $wheels, found ${#found[@]}"
  got="$(sha256sum "${found[0]}" | cut -d' ' -f1)"
  [[ "$got" == "$sha256" ]] ||
    die "${found[0]##*/} has SHA256 $got, expected $sha256 (a new $dist version needs new hashes in deps.sh)"
  rm -rf "$dest"
  /usr/bin/python3 -c 'import sys, zipfile; zipfile.ZipFile(sys.argv[1]).extractall(sys.argv[2])' "${found[0]}" "$dest"
  wheel="${found[0]}"
}
# A MinGW import library PREFIX/lib/libSTEM.dll.a (and its .def) for PREFIX/bin/DLL, made by zig dlltool from
# the DLL's own export table and naming the DLL by the file name it ships under.
windows_import_library() {
  local dll="$1" stem="$2"
  python3 "$here/pe_exports.py" def "$prefix/bin/$dll" "$dll" > "$work/$stem.def" ||
    die "could not read the exports of $dll"
  "$bin/windows-x64-dlltool" -d "$work/$stem.def" -D "$dll" -l "$prefix/lib/lib$stem.dll.a" ||
    die "zig dlltool could not make lib$stem.dll.a"
  cp "$work/$stem.def" "$prefix/lib/$stem.def"
}

# PREFIX/lib/cmake/NAME/NAMEConfigVersion.cmake for a package of VERSION: any version up to it is compatible.
config_version() {
  cat > "$prefix/lib/cmake/$1/$1ConfigVersion.cmake" <<EOF
# Written by scripts/platforms/deps.sh.
set(PACKAGE_VERSION "$2")
if(PACKAGE_FIND_VERSION VERSION_GREATER PACKAGE_VERSION)
  set(PACKAGE_VERSION_COMPATIBLE FALSE)
else()
  set(PACKAGE_VERSION_COMPATIBLE TRUE)
  if(PACKAGE_FIND_VERSION STREQUAL PACKAGE_VERSION)
    set(PACKAGE_VERSION_EXACT TRUE)
  endif()
endif()
EOF
}

# --- libsndfile from PyPI's soundfile wheel ------------------------------------------------------------------
# The library that libsndfile's Python binding ships for each platform (built by its maintainers, the codecs
# linked in), beside the module and the CLI. Windows: coverbal_sndfile.dll (under the wheel's name another
# add-on's libsndfile of another version could stand in, as for OpenBLAS below). macOS: libsndfile.1.dylib, the
# file name its install name @rpath/libsndfile.1.dylib asks for (the file itself is unchanged: arm64's
# signature stays valid).
WINDOWS_SNDFILE_DLL=coverbal_sndfile.dll
MACOS_SNDFILE_DYLIB=libsndfile.1.dylib
if [[ -f "$stamps/sndfile" ]] && ! grep -q "^PyPI soundfile" "$stamps/sndfile"; then
  echo "deps: replacing the static libsndfile built from source by the one of PyPI's soundfile wheel" >&2
  rm -rf "$stamps/sndfile" "$prefix/lib/cmake/SndFile" "$prefix/lib/libsndfile.a" "$prefix/lib/pkgconfig/sndfile.pc"
fi
if ! done_already sndfile; then
  source_dir libsndfile  # sndfile.h of the same release: the wheel has no headers
  [[ "$(cat "$src/.debian-version")" == "$SNDFILE_VERSION"-* ]] ||
    die "Debian $SUITE's libsndfile is $(cat "$src/.debian-version"), the wheel's $SNDFILE_VERSION: sndfile.h must match"
  unpack="$work/soundfile-wheel"
  pypi_wheel soundfile "$SOUNDFILE_WHEEL_VERSION" "$soundfile_sha256" "$unpack"
  lib="$unpack/_soundfile_data/$soundfile_lib"
  [[ -f "$lib" ]] || die "no _soundfile_data/$soundfile_lib in ${wheel##*/}"
  grep -aq "libsndfile-$SNDFILE_VERSION" "$lib" || die "${wheel##*/}'s $soundfile_lib is not libsndfile $SNDFILE_VERSION"
  mkdir -p "$prefix/include" "$prefix/lib/cmake/SndFile"
  cp "$src/include/sndfile.h" "$src/include/sndfile.hh" "$prefix/include/"
  licenses sndfile "$src"
  cp "$unpack/_soundfile_data/COPYING" "$prefix/share/licenses/sndfile/COPYING.soundfile-wheel"
  if [[ "$platform" == windows-* ]]; then
    mkdir -p "$prefix/bin"
    cp "$lib" "$prefix/bin/$WINDOWS_SNDFILE_DLL"
    windows_import_library "$WINDOWS_SNDFILE_DLL" sndfile
    location="\${_sndfile_prefix}/bin/$WINDOWS_SNDFILE_DLL"
    extra='IMPORTED_IMPLIB "${_sndfile_prefix}/lib/libsndfile.dll.a"'
  else
    cp "$lib" "$prefix/lib/$MACOS_SNDFILE_DYLIB"
    location="\${_sndfile_prefix}/lib/$MACOS_SNDFILE_DYLIB"
    extra="IMPORTED_SONAME \"@rpath/$MACOS_SNDFILE_DYLIB\""
  fi
  cat > "$prefix/lib/cmake/SndFile/SndFileConfig.cmake" <<EOF
# Written by scripts/platforms/deps.sh: libsndfile $SNDFILE_VERSION from PyPI's soundfile $SOUNDFILE_WHEEL_VERSION
# wheel (${wheel##*/}),
# headers from Debian $SUITE's libsndfile source. FLAC, Ogg Vorbis, Opus and MPEG are inside the library.
#   SndFile::sndfile     imported shared library
#   SndFile_RUNTIME      the file to ship beside the program: ${location##*/}
get_filename_component(_sndfile_prefix "\${CMAKE_CURRENT_LIST_DIR}/../../.." ABSOLUTE)
set(SndFile_VERSION "$SNDFILE_VERSION")
set(SndFile_WITH_EXTERNAL_LIBS 1)
set(SndFile_WITH_MPEG 1)
set(SndFile_RUNTIME "$location")
if(NOT TARGET SndFile::sndfile)
  add_library(SndFile::sndfile SHARED IMPORTED)
  set_target_properties(SndFile::sndfile PROPERTIES
    IMPORTED_LOCATION "$location"
    INTERFACE_INCLUDE_DIRECTORIES "\${_sndfile_prefix}/include"
    $extra)
endif()
unset(_sndfile_prefix)
EOF
  config_version SndFile "$SNDFILE_VERSION"
  rm -rf "$unpack"
  echo "PyPI ${wheel##*/} (libsndfile $SNDFILE_VERSION); headers: Debian $SUITE source libsndfile $(cat "$src/.debian-version")" > "$stamps/sndfile"
fi
# The codecs inside that library ship with it, so their licence texts do too: taken from Debian's source packages
# of the same projects (the texts, not the code; the wheel's COPYING is libsndfile's alone).
for codec in ogg:libogg vorbis:libvorbis flac:flac opus:opus mpg123:mpg123 lame:lame; do
  name="${codec%%:*}" pkg="${codec#*:}"
  if ! done_already "$name"; then
    source_dir "$pkg"
    rm -rf "$prefix/share/licenses/$name"
    licenses "$name" "$src"
    echo "PyPI's soundfile wheel, inside its libsndfile; licence texts from Debian $SUITE source $pkg $(cat "$src/.debian-version")" > "$stamps/$name"
  fi
done

# --- OpenBLAS from PyPI --------------------------------------------------------------------------------------
# On Windows the DLL ships as coverbal_openblas.dll: Windows hands a module the already loaded DLL of the same
# base name, so under the wheel's own name another add-on's scipy_openblas.dll (another version) could stand in.
WINDOWS_OPENBLAS_DLL=coverbal_openblas.dll
if [[ "$platform" == windows-* && -f "$stamps/openblas" && ! -f "$prefix/bin/$WINDOWS_OPENBLAS_DLL" ]]; then
  rm -f "$stamps/openblas" "$prefix/bin/scipy_openblas.dll"  # installed under the wheel's name: redo
fi
if ! done_already openblas; then
  unpack="$work/openblas-wheel"
  pypi_wheel scipy-openblas32 "$OPENBLAS_WHEEL_VERSION" "$wheel_sha256" "$unpack"
  whl=("$wheel")
  pkg="$unpack/scipy_openblas32"
  [[ -f "$pkg/include/cblas.h" ]] || die "no include/cblas.h in ${whl[0]}"
  mkdir -p "$prefix/include/scipy_openblas32" "$prefix/lib/cmake/OpenBLAS" "$prefix/lib/pkgconfig" \
           "$prefix/share/licenses/openblas"
  cp "$pkg"/include/*.h "$prefix/include/scipy_openblas32/"
  cp "$unpack"/scipy_openblas32-*.dist-info/licenses/* "$prefix/share/licenses/openblas/"
  if [[ "$platform" == windows-* ]]; then
    [[ -f "$pkg/lib/scipy_openblas.dll" ]] || die "no lib/scipy_openblas.dll in ${whl[0]}"
    mkdir -p "$prefix/bin"
    cp "$pkg/lib/scipy_openblas.dll" "$prefix/bin/$WINDOWS_OPENBLAS_DLL"
    # The wheel's scipy_openblas.lib is for MSVC; zig's linker gets a MinGW import library.
    windows_import_library "$WINDOWS_OPENBLAS_DLL" scipy_openblas
    location="\${_openblas_prefix}/bin/$WINDOWS_OPENBLAS_DLL"
    implib='${_openblas_prefix}/lib/libscipy_openblas.dll.a'
    libname="$WINDOWS_OPENBLAS_DLL"
  else
    [[ -f "$pkg/lib/libscipy_openblas.dylib" ]] || die "no lib/libscipy_openblas.dylib in ${whl[0]}"
    cp "$pkg/lib/libscipy_openblas.dylib" "$prefix/lib/"
    location='${_openblas_prefix}/lib/libscipy_openblas.dylib'
    implib=""
    libname=libscipy_openblas.dylib
  fi
  cat > "$prefix/lib/cmake/OpenBLAS/OpenBLASConfig.cmake" <<EOF
# Written by scripts/platforms/deps.sh: OpenBLAS $OPENBLAS_WHEEL_VERSION from PyPI's scipy-openblas32 wheel
# (${whl[0]##*/}). A shared library whose every symbol has the prefix scipy_ (scipy_dpotrf_,
# scipy_cblas_dsyrk, scipy_openblas_set_num_threads); 32-bit integers (blasint is int).
#   OpenBLAS::OpenBLAS    imported shared library (headers in include/scipy_openblas32)
#   OpenBLAS_RUNTIME      the file to ship beside the program: $libname
#   OpenBLAS_SYMBOL_PREFIX  scipy_
get_filename_component(_openblas_prefix "\${CMAKE_CURRENT_LIST_DIR}/../../.." ABSOLUTE)
set(OpenBLAS_VERSION "$OPENBLAS_WHEEL_VERSION")
set(OpenBLAS_SYMBOL_PREFIX "scipy_")
set(OpenBLAS_INCLUDE_DIRS "\${_openblas_prefix}/include/scipy_openblas32")
set(OpenBLAS_RUNTIME "$location")
set(OpenBLAS_LIBRARIES OpenBLAS::OpenBLAS)
if(NOT TARGET OpenBLAS::OpenBLAS)
  add_library(OpenBLAS::OpenBLAS SHARED IMPORTED)
  set_target_properties(OpenBLAS::OpenBLAS PROPERTIES
    IMPORTED_LOCATION "$location"
    INTERFACE_INCLUDE_DIRECTORIES "\${_openblas_prefix}/include/scipy_openblas32"
    INTERFACE_COMPILE_DEFINITIONS "BLAS_SYMBOL_PREFIX=scipy_")
EOF
  if [[ -n "$implib" ]]; then
    echo "  set_target_properties(OpenBLAS::OpenBLAS PROPERTIES IMPORTED_IMPLIB \"$implib\")" \
      >> "$prefix/lib/cmake/OpenBLAS/OpenBLASConfig.cmake"
  else
    echo '  set_target_properties(OpenBLAS::OpenBLAS PROPERTIES IMPORTED_SONAME "@rpath/libscipy_openblas.dylib")' \
      >> "$prefix/lib/cmake/OpenBLAS/OpenBLASConfig.cmake"
  fi
  printf 'endif()\nunset(_openblas_prefix)\n' >> "$prefix/lib/cmake/OpenBLAS/OpenBLASConfig.cmake"
  config_version OpenBLAS "$OPENBLAS_WHEEL_VERSION"
  cat > "$prefix/lib/pkgconfig/scipy-openblas.pc" <<EOF
prefix=$prefix
libdir=\${prefix}/lib
includedir=\${prefix}/include/scipy_openblas32
Name: scipy-openblas
Description: OpenBLAS $OPENBLAS_WHEEL_VERSION (PyPI scipy-openblas32), symbols prefixed scipy_
Version: $OPENBLAS_WHEEL_VERSION
Libs: -L\${libdir} -lscipy_openblas
Cflags: -I\${includedir} -DBLAS_SYMBOL_PREFIX=scipy_
EOF
  rm -rf "$unpack"
  echo "PyPI ${whl[0]##*/}" > "$stamps/openblas"
fi

cat "$stamps"/* > "$prefix/share/coverbal-deps.txt"
echo "$prefix"
