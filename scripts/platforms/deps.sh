#!/usr/bin/env bash
# Cross-builds the core's third-party libraries for one release platform (windows-x64, macos-arm64, macos-x64)
# with zig (scripts/platforms/toolchain.sh, cmake/toolchains/zig.cmake), as static Release (-O2) libraries, into
# the CMake install prefix BUILD_DIR/platforms/PLATFORM/deps (include/, lib/, lib/cmake/, share/licenses/NAME/):
#   ogg, vorbis, flac, opus, mpg123 (libmpg123 only: the MPEG audio decoder; autotools), lame (libmp3lame
#   only: the MP3 encoder; autotools), sndfile (FLAC, Ogg, Vorbis, Opus and MPEG: reads MPEG layer I-III
#   through libmpg123, writes MP3 through libmp3lame; its CMake package's SndFile::sndfile links all of them),
#   samplerate, googletest (gtest, gmock, gtest_main), and the header-only eigen3 and nlohmann_json, each from
#   Debian's source package of one fixed suite (SUITE below, whatever this machine runs, so that Debian 12 and
#   13 hosts build the same versions);
#   openblas: PyPI's scipy-openblas32 wheel for the platform (a shared library, symbols prefixed scipy_), with a
#   MinGW import library made by zig dlltool for Windows (the DLL renamed coverbal_openblas.dll) and a CMake
#   package OpenBLAS (OpenBLAS::OpenBLAS).
# Sources are fetched once (apt-get source, through this machine's own mirror and keyring, with a private apt
# state below the build folder: the system's apt lists are not touched) into BUILD_DIR/platforms/sources and
# shared by the platforms. A library whose stamp (PREFIX/share/coverbal-deps/NAME) exists is skipped: delete it,
# or the prefix, to rebuild (a sndfile installed before MPEG support is rebuilt by itself). Build logs:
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
# The wheel's platform tag for pip, and the SHA256 of the wheel of OPENBLAS_WHEEL_VERSION it brings.
case "$platform" in
  windows-x64) wheel_platform=win_amd64
               wheel_sha256=cac5235c66b11772d973d341da347acb87495bd6de35caa042c512f61772ac47 ;;
  macos-arm64) wheel_platform=macosx_11_0_arm64
               wheel_sha256=e193d935c0f0392232b168c4a42dc7089aba275f1239671ef6b17103fe5fbc5a ;;
  macos-x64) wheel_platform=macosx_11_0_x86_64  # pip also takes older tags: the wheel is macosx_10_13_x86_64
             wheel_sha256=5265d7eed1475a6b711695fd1f5c2d247a793e5e150b0ced2bbbfbfa88add6c4 ;;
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
# The GNU triplet of the platform for autotools' --host (--build is the source's own config.guess).
case "$platform" in
  windows-x64) host_triplet=x86_64-w64-mingw32 ;;
  macos-arm64) host_triplet=aarch64-apple-darwin20 ;;
  macos-x64) host_triplet=x86_64-apple-darwin20 ;;
esac
# Configures (out of tree, with the zig wrappers, --host, static libraries only), builds and installs the
# autotools project SRC as NAME, with the extra configure arguments that follow. The source's own configure
# script and Makefile.in are used as they are (no autoreconf).
autotools_build() {
  local name="$1" src="$2"; shift 2
  local b="$work/$name" log="$work/$name.log" start=$SECONDS guess
  guess="$(find "$src" -maxdepth 2 -name config.guess -print -quit)"
  [[ -n "$guess" ]] || die "no config.guess in $src"
  rm -rf "$b" && mkdir -p "$b"
  echo "deps: building $name for $platform (log: $log)" >&2
  if ! { (cd "$b" && "$src/configure" --host="$host_triplet" --build="$(sh "$guess")" --prefix="$prefix" \
            --libdir="$prefix/lib" --includedir="$prefix/include" --enable-static --disable-shared --with-pic \
            --disable-dependency-tracking CC="$bin/$platform-cc" AR="$bin/$platform-ar" \
            RANLIB="$bin/$platform-ranlib" CFLAGS="-O2 -DNDEBUG" CPPFLAGS="" LDFLAGS="" LIBS="" \
            PKG_CONFIG_LIBDIR="$prefix/lib/pkgconfig" PKG_CONFIG_PATH="" "$@") &&
         make -C "$b" -j"$jobs" && make -C "$b" install; } > "$log" 2>&1; then
    tail -n 40 "$log" >&2
    die "building $name for $platform failed (full log: $log; configure's: $b/config.log)"
  fi
  rm -rf "$b"  # the log stays
  echo "deps: $name built in $((SECONDS - start)) s" >&2
}
# Builds Debian source package PKG as NAME with autotools (see autotools_build), copies its licences, writes its
# stamp.
debian_autotools_lib() {
  local name="$1" pkg="$2"; shift 2
  done_already "$name" && return 0
  source_dir "$pkg"
  autotools_build "$name" "$src" "$@"
  licenses "$name" "$src"
  echo "Debian $SUITE source $pkg $(cat "$src/.debian-version")" > "$stamps/$name"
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

debian_lib ogg libogg -DINSTALL_DOCS=OFF
debian_lib vorbis libvorbis
# FLAC and Opus: no stack protector or _FORTIFY_SOURCE (MinGW would need libssp for them; Debian's hardening
# flags are its own packaging choice); FLAC's threads only speed up its encoder.
debian_lib flac flac -DBUILD_PROGRAMS=OFF -DBUILD_EXAMPLES=OFF -DBUILD_DOCS=OFF -DINSTALL_MANPAGES=OFF \
  -DBUILD_CXXLIBS=OFF -DWITH_OGG=ON -DWITH_STACK_PROTECTOR=OFF -DWITH_FORTIFY_SOURCE=OFF \
  -DENABLE_MULTITHREADING=OFF
opus_args=()
# Opus presumes NEON only when the processor is called "aarch64"; CMake (and macOS) call it arm64. NEON is part
# of every arm64 CPU (opus has no run-time detection for Apple arm64 and says so in its configure log).
[[ "$platform" == macos-arm64 ]] && opus_args+=(-DOPUS_PRESUME_NEON=ON)
debian_lib opus opus "${opus_args[@]}" -DOPUS_BUILD_PROGRAMS=OFF -DOPUS_BUILD_TESTING=OFF -DOPUS_STACK_PROTECTOR=OFF \
  -DOPUS_FORTIFY_SOURCE=OFF -DOPUS_INSTALL_PKG_CONFIG_MODULE=ON -DOPUS_INSTALL_CMAKE_CONFIG_MODULE=ON
# libmpg123 alone (no programs, no libout123 and its output modules, no libsyn123), with mpg123's own decoder
# choice for the CPU: x86-64 (SSE and AVX assembly picked at run time, generic C decoders as the fallback) and
# aarch64 (NEON64 assembly and the generic C decoders); zig's clang assembles both for Windows and macOS.
mpg123_cpu=x86-64
[[ "$platform" == macos-arm64 ]] && mpg123_cpu=aarch64
debian_autotools_lib mpg123 mpg123 --disable-components --enable-libmpg123 --with-cpu="$mpg123_cpu" \
  --disable-modules --with-network=none
# libmp3lame alone: no lame program, no GTK frame analyser, no nasm (LAME's assembly is 32-bit x86 only), and
# no mpglib decoder inside it (its hip_* API: libsndfile decodes MPEG with libmpg123).
debian_autotools_lib lame lame --disable-frontend --disable-mp3x --disable-mp3rtp --disable-gtktest \
  --disable-nasm --disable-decoder
sndfile_config="$prefix/lib/cmake/SndFile/SndFileConfig.cmake"
# A libsndfile installed before MPEG support (stamp there, SndFile_WITH_MPEG 0 in its package) is rebuilt.
if [[ -f "$stamps/sndfile" ]] && ! grep -q 'SndFile_WITH_MPEG 1' "$sndfile_config" 2>/dev/null; then
  echo "deps: the installed sndfile has no MPEG support; rebuilding it" >&2
  rm -rf "$stamps/sndfile" "$prefix/lib/cmake/SndFile"
fi
# The link flags that the static libmpg123 needs beyond itself (Libs.private of its libmpg123.pc: Windows'
# shlwapi for its Unicode path helpers, libm), as CMake link items; macOS has libm in libSystem.
mpg123_private_libs() {
  local flag
  for flag in $(sed -n 's/^Libs\.private://p' "$prefix/lib/pkgconfig/libmpg123.pc"); do
    case "$flag" in
      -lm) [[ "$platform" == macos-* ]] || echo m ;;
      -l*) echo "${flag#-l}" ;;
    esac
  done
}
sndfile_args=()
# Windows: FLAC's headers declare its functions dllimport unless told that libFLAC is static.
[[ "$platform" == windows-* ]] && sndfile_args+=(-DCMAKE_C_FLAGS=-DFLAC__NO_DLL)
debian_lib sndfile libsndfile "${sndfile_args[@]}" -DBUILD_PROGRAMS=OFF -DBUILD_EXAMPLES=OFF -DBUILD_REGTEST=OFF \
  -DENABLE_EXTERNAL_LIBS=ON -DENABLE_MPEG=ON -DENABLE_CPACK=OFF -DINSTALL_MANPAGES=OFF \
  -DINSTALL_PKGCONFIG_MODULE=ON -DCMAKE_DISABLE_FIND_PACKAGE_ALSA=ON -DCMAKE_DISABLE_FIND_PACKAGE_Speex=ON \
  -DCMAKE_DISABLE_FIND_PACKAGE_SQLite3=ON
# libsndfile quietly leaves MPEG out when it does not find both libraries.
grep -q 'SndFile_WITH_MPEG 1' "$sndfile_config" || {
  rm -f "$stamps/sndfile"
  die "libsndfile was configured without MPEG: mpg123 or mp3lame not found (see $work/sndfile.log)"
}
# libsndfile's installed Findmpg123.cmake makes MPG123::libmpg123 of the library file alone; this prefix's static
# libmpg123 needs its system libraries too, so that SndFile::sndfile links them (added once).
find_mpg123="$prefix/lib/cmake/SndFile/Findmpg123.cmake"
mpg123_links="$(mpg123_private_libs | tr '\n' ' ')"
if [[ -n "${mpg123_links// }" ]] && ! grep -q 'scripts/platforms/deps.sh' "$find_mpg123"; then
  cat >> "$find_mpg123" <<CMAKE

# Added by scripts/platforms/deps.sh: the system libraries that the static libmpg123 of this prefix needs
# (Libs.private of its libmpg123.pc).
if (mpg123_FOUND AND TARGET MPG123::libmpg123)
	get_property (_coverbal_links TARGET MPG123::libmpg123 PROPERTY INTERFACE_LINK_LIBRARIES)
	foreach (_coverbal_lib ${mpg123_links% })
		list (FIND _coverbal_links "\${_coverbal_lib}" _coverbal_index)
		if (_coverbal_index EQUAL -1)
			set_property (TARGET MPG123::libmpg123 APPEND PROPERTY INTERFACE_LINK_LIBRARIES "\${_coverbal_lib}")
		endif ()
	endforeach ()
	unset (_coverbal_links)
	unset (_coverbal_lib)
	unset (_coverbal_index)
endif ()
CMAKE
fi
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

# --- OpenBLAS from PyPI --------------------------------------------------------------------------------------
# On Windows the DLL ships as coverbal_openblas.dll: Windows hands a module the already loaded DLL of the same
# base name, so under the wheel's own name another add-on's scipy_openblas.dll (another version) could stand in.
WINDOWS_OPENBLAS_DLL=coverbal_openblas.dll
if [[ "$platform" == windows-* && -f "$stamps/openblas" && ! -f "$prefix/bin/$WINDOWS_OPENBLAS_DLL" ]]; then
  rm -f "$stamps/openblas" "$prefix/bin/scipy_openblas.dll"  # installed under the wheel's name: redo
fi
if ! done_already openblas; then
  echo "deps: scipy-openblas32 $OPENBLAS_WHEEL_VERSION ($wheel_platform) from PyPI" >&2
  wheels="$top/wheels/$platform"
  mkdir -p "$wheels"
  /usr/bin/python3 -m pip download --quiet --disable-pip-version-check --no-deps --only-binary=:all: \
    --platform "$wheel_platform" -d "$wheels" "scipy-openblas32==$OPENBLAS_WHEEL_VERSION" >&2 ||
    die "pip could not download scipy-openblas32==$OPENBLAS_WHEEL_VERSION for $wheel_platform"
  shopt -s nullglob
  whl=("$wheels"/scipy_openblas32-"$OPENBLAS_WHEEL_VERSION"-*.whl)
  shopt -u nullglob
  ((${#whl[@]} == 1)) || die "expected one scipy-openblas32 wheel in $wheels, found ${#whl[@]}"
  got_sha256="$(sha256sum "${whl[0]}" | cut -d' ' -f1)"
  [[ "$got_sha256" == "$wheel_sha256" ]] ||
    die "${whl[0]##*/} has SHA256 $got_sha256, expected $wheel_sha256 (a new OPENBLAS_WHEEL_VERSION needs new hashes)"
  unpack="$work/openblas-wheel"
  rm -rf "$unpack"
  /usr/bin/python3 -c 'import sys, zipfile; zipfile.ZipFile(sys.argv[1]).extractall(sys.argv[2])' "${whl[0]}" "$unpack"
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
    # The wheel's scipy_openblas.lib is for MSVC; zig's linker gets a MinGW import library made from the
    # DLL's own export table, naming the DLL by its new name.
    python3 "$here/pe_exports.py" def "$prefix/bin/$WINDOWS_OPENBLAS_DLL" "$WINDOWS_OPENBLAS_DLL" > "$work/scipy_openblas.def" ||
      die "could not read the exports of $WINDOWS_OPENBLAS_DLL"
    "$bin/windows-x64-dlltool" -d "$work/scipy_openblas.def" -D "$WINDOWS_OPENBLAS_DLL" \
      -l "$prefix/lib/libscipy_openblas.dll.a" || die "zig dlltool could not make libscipy_openblas.dll.a"
    cp "$work/scipy_openblas.def" "$prefix/lib/scipy_openblas.def"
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
  cat > "$prefix/lib/cmake/OpenBLAS/OpenBLASConfigVersion.cmake" <<EOF
# Written by scripts/platforms/deps.sh.
set(PACKAGE_VERSION "$OPENBLAS_WHEEL_VERSION")
if(PACKAGE_FIND_VERSION VERSION_GREATER PACKAGE_VERSION)
  set(PACKAGE_VERSION_COMPATIBLE FALSE)
else()
  set(PACKAGE_VERSION_COMPATIBLE TRUE)
  if(PACKAGE_FIND_VERSION STREQUAL PACKAGE_VERSION)
    set(PACKAGE_VERSION_EXACT TRUE)
  endif()
endif()
EOF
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
