#!/usr/bin/env bash
# Builds the libraries the self-contained Python module links statically (issue 19): zlib, libpng, libjpeg-turbo,
# libtiff, Imath, OpenEXR, oneTBB and OpenImageIO with only the EXR, PNG, JPEG, TIFF and HDR formats. Every one is
# compiled from its Debian source tarball (`apt-get source`) as a PIC static archive with hidden symbols, into
#
#     PREFIX/{include,lib}        (PREFIX is the first argument)
#
# and PREFIX/.done marks a finished build, so a second run returns at once. Versions: Debian 12's, except
# OpenImageIO, whose bookworm tarball is not served here: trixie's 2.5.18 (its symbols live in the namespace
# OpenImageIO_stbvh_v2_5, hidden anyway). No network but the Debian registry is needed.
set -euo pipefail
PREFIX=$(realpath -m "${1:?usage: build_static_deps.sh PREFIX}")
JOBS=${JOBS:-2}
NICE=${NICE:-15}   # the CPU is shared: the compilers run at this niceness
if [ -e "$PREFIX/.done" ]; then echo "static deps: cached in $PREFIX"; exit 0; fi
HERE=$(cd "$(dirname "$0")" && pwd)
WORK="$PREFIX.work"
mkdir -p "$PREFIX" "$WORK/src"
LOG="$WORK/build.log"
: >"$LOG"
start=$(date +%s)

# Build tools and header-only libraries OpenImageIO needs at compile time (fmt and robin-map are header-only;
# Boost.Thread's static archive is linked into the module: OIIO's texture system uses thread_specific_ptr).
need=""
for p in cmake g++ dpkg-dev libfmt-dev robin-map-dev libboost-dev libboost-thread1.74-dev; do
  dpkg-query -W -f='${Status}\n' "$p" 2>/dev/null | grep -q 'install ok installed' || need="$need $p"
done
if [ -n "$need" ]; then apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $need; fi

# deb-src entries: bookworm's (as `make build-tbb-tsan` adds) and trixie's for OpenImageIO.
if ! grep -rqs '^Types: deb-src' /etc/apt/sources.list.d/; then
  sed 's/^Types: deb$/Types: deb-src/' /etc/apt/sources.list.d/debian.sources >/etc/apt/sources.list.d/stbvh-deb-src.sources
  apt-get update -qq
fi
if ! apt-cache showsrc openimageio 2>/dev/null | grep -q '^Version: 2\.5'; then
  printf 'Types: deb-src\nURIs: http://deb.debian.org/debian\nSuites: trixie\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' \
    >/etc/apt/sources.list.d/stbvh-trixie-src.sources
  apt-get update -qq
fi

# fetch PKG[=VERSION] DIRGLOB: downloads the source package and unpacks its upstream tarball (some .dsc/.debian
# files are not served here; the upstream tarball is all we build from). Prints the unpacked directory.
fetch() {
  local spec=$1 glob=$2 dir
  dir=$(find "$WORK/src" -mindepth 1 -maxdepth 1 -type d -name "$glob" | head -1)
  if [ -z "$dir" ]; then
    (cd "$WORK/src" && apt-get source -qq --download-only "$spec" >>"$LOG" 2>&1 || true)
    local tarball
    tarball=$(find "$WORK/src" -maxdepth 1 -name "${spec%%[=/]*}_*.orig.tar.*" ! -name '*.asc' | sort | tail -1)
    [ -n "$tarball" ] || { echo "static deps: no source tarball for $spec (see $LOG)" >&2; exit 1; }
    tar -C "$WORK/src" -xf "$tarball"
    dir=$(find "$WORK/src" -mindepth 1 -maxdepth 1 -type d -name "$glob" | head -1)
  fi
  echo "$dir"
}

FLAGS="-O2 -fPIC -fvisibility=hidden"
COMMON=(-DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX="$PREFIX" -DCMAKE_PREFIX_PATH="$PREFIX"
        -DCMAKE_INSTALL_LIBDIR=lib -DCMAKE_POSITION_INDEPENDENT_CODE=ON -DBUILD_SHARED_LIBS=OFF
        "-DCMAKE_C_FLAGS=$FLAGS" "-DCMAKE_CXX_FLAGS=$FLAGS -fvisibility-inlines-hidden"
        -DCMAKE_C_VISIBILITY_PRESET=hidden -DCMAKE_CXX_VISIBILITY_PRESET=hidden -DCMAKE_VISIBILITY_INLINES_HIDDEN=ON
        -DCMAKE_FIND_PACKAGE_PREFER_CONFIG=OFF -DBUILD_TESTING=OFF)

# cmake_build NAME SRC [cmake args...]: configure, build and install one library, timing it.
cmake_build() {
  local name=$1 src=$2; shift 2
  if [ -e "$PREFIX/.done-$name" ]; then return; fi   # each library is cached on its own: a failed run resumes
  local t0=$(date +%s)
  echo "static deps: building $name ($(basename "$src"))"
  cmake -S "$src" -B "$WORK/build-$name" "${COMMON[@]}" "$@" >>"$LOG" 2>&1 || { tail -30 "$LOG"; exit 1; }
  nice -n "$NICE" cmake --build "$WORK/build-$name" -j "$JOBS" >>"$LOG" 2>&1 || { tail -40 "$LOG"; exit 1; }
  cmake --install "$WORK/build-$name" >>"$LOG" 2>&1 || { tail -30 "$LOG"; exit 1; }
  echo "static deps: $name took $(( $(date +%s) - t0 )) s" | tee -a "$PREFIX/build-times.txt"
  touch "$PREFIX/.done-$name"
}

zlib=$(fetch zlib/bookworm 'zlib-*')
if [ ! -e "$PREFIX/.done-zlib" ]; then   # Debian's dfsg tarball lacks the files zlib's CMake wants: ./configure
  t0=$(date +%s); echo "static deps: building zlib ($(basename "$zlib"))"
  (cd "$zlib" && CFLAGS="$FLAGS" ./configure --static --prefix="$PREFIX" --libdir="$PREFIX/lib" >>"$LOG" 2>&1 &&
   nice -n "$NICE" make -j "$JOBS" libz.a >>"$LOG" 2>&1 && make install >>"$LOG" 2>&1) || { tail -30 "$LOG"; exit 1; }
  echo "static deps: zlib took $(( $(date +%s) - t0 )) s" | tee -a "$PREFIX/build-times.txt"
  touch "$PREFIX/.done-zlib"
fi

png=$(fetch libpng1.6/bookworm 'libpng-*')
cmake_build png "$png" -DPNG_SHARED=OFF -DPNG_STATIC=ON -DPNG_TESTS=OFF -DPNG_EXECUTABLES=OFF \
  -DZLIB_LIBRARY="$PREFIX/lib/libz.a" -DZLIB_INCLUDE_DIR="$PREFIX/include"

jpeg=$(fetch libjpeg-turbo/bookworm 'libjpeg-turbo-*')
# libjpeg-turbo resolves a relative CMAKE_INSTALL_LIBDIR against the working directory: give it absolute.
cmake_build jpeg "$jpeg" -DCMAKE_INSTALL_LIBDIR="$PREFIX/lib" -DENABLE_SHARED=OFF -DENABLE_STATIC=ON -DWITH_TURBOJPEG=OFF -DWITH_JAVA=OFF \
  -DREQUIRE_SIMD=OFF

tiff=$(fetch tiff/bookworm 'libtiff-v*')
# FindJPEG and FindTIFF (CMake 3.25) read *_LIBRARY_RELEASE: without it JPEG::JPEG is JPEG::JPEG-NOTFOUND.
cmake_build tiff "$tiff" -Dtiff-tools=OFF -Dtiff-tests=OFF -Dtiff-contrib=OFF -Dtiff-docs=OFF -Dcxx=OFF \
  -Djbig=OFF -Dlerc=OFF -Dlzma=OFF -Dzstd=OFF -Dwebp=OFF -Dlibdeflate=OFF -Djpeg12=OFF -Dold-jpeg=OFF \
  -DZLIB_LIBRARY="$PREFIX/lib/libz.a" -DZLIB_INCLUDE_DIR="$PREFIX/include" \
  -DJPEG_LIBRARY="$PREFIX/lib/libjpeg.a" -DJPEG_LIBRARY_RELEASE="$PREFIX/lib/libjpeg.a" \
  -DJPEG_INCLUDE_DIR="$PREFIX/include"

imath=$(fetch imath/bookworm 'Imath-*')
cmake_build imath "$imath" -DPYTHON=OFF -DIMATH_INSTALL_PKG_CONFIG=OFF

exr=$(fetch openexr/bookworm 'openexr-*')
cmake_build openexr "$exr" -DOPENEXR_BUILD_TOOLS=OFF -DOPENEXR_INSTALL_EXAMPLES=OFF -DOPENEXR_INSTALL_TOOLS=OFF \
  -DOPENEXR_INSTALL_PKG_CONFIG=OFF -DZLIB_LIBRARY="$PREFIX/lib/libz.a" -DZLIB_INCLUDE_DIR="$PREFIX/include"

tbb=$(fetch onetbb/bookworm 'oneTBB-*')
cmake_build tbb "$tbb" -DTBB_TEST=OFF -DTBB_EXAMPLES=OFF -DTBB_STRICT=OFF -DTBBMALLOC_BUILD=OFF \
  -DTBB_DISABLE_HWLOC_AUTOMATIC_SEARCH=ON

oiio=$(fetch openimageio/trixie 'OpenImageIO-*')
# C++17: std::filesystem instead of Boost.Filesystem (with C++14 OIIO wants libboost_filesystem). Boost.Thread
# serves Sysutil::physical_concurrency() (the standard library's count replaces it) and thread_specific_ptr in
# the texture system (the module links Debian's static libboost_thread.a for that: cmake/self_contained.cmake).
sed -i -e 's/boost::thread::physical_concurrency()/std::thread::hardware_concurrency()/' \
       -e 's|^#    include <boost/thread.hpp>|#    include <thread>|' "$oiio/src/libutil/sysutil.cpp"
plugins_off=""
for p in BMP CINEON DDS DPX FITS ICO IFF PNM PSD RLA SGI SOFTIMAGE TARGA ZFILE NULL TERM JPEG2000 WEBP GIF \
         Libheif LibRaw OpenJPEG OpenVDB Ptex DCMTK FFmpeg Nuke OpenCV Freetype OpenColorIO TBB JXL R3DSDK; do
  plugins_off="$plugins_off -DENABLE_$p=OFF"
done
# shellcheck disable=SC2086
cmake_build openimageio "$oiio" -DOIIO_NAMESPACE=OpenImageIO_stbvh -DCMAKE_CXX_STANDARD=17 -DOIIO_BUILD_TOOLS=OFF \
  -DOIIO_BUILD_TESTS=OFF -DUSE_PYTHON=OFF -DUSE_QT=OFF -DBUILD_DOCS=OFF -DINSTALL_DOCS=OFF -DINSTALL_FONTS=OFF \
  -DEMBEDPLUGINS=ON -DLINKSTATIC=ON -DOIIO_DISABLE_BOOST_STACKTRACE=ON -DUSE_CCACHE=OFF -DSTOP_ON_WARNING=OFF \
  -DBUILD_MISSING_DEPS=OFF -DBUILD_MISSING_FMT=OFF -DBUILD_MISSING_ROBINMAP=OFF -DBoost_USE_STATIC_LIBS=ON \
  -DZLIB_LIBRARY="$PREFIX/lib/libz.a" -DZLIB_INCLUDE_DIR="$PREFIX/include" \
  -DPNG_LIBRARY="$PREFIX/lib/libpng16.a" -DPNG_PNG_INCLUDE_DIR="$PREFIX/include" \
  -DTIFF_LIBRARY="$PREFIX/lib/libtiff.a" -DTIFF_LIBRARY_RELEASE="$PREFIX/lib/libtiff.a" \
  -DTIFF_INCLUDE_DIR="$PREFIX/include" -DJPEG_LIBRARY="$PREFIX/lib/libjpeg.a" \
  -DJPEG_LIBRARY_RELEASE="$PREFIX/lib/libjpeg.a" -DJPEG_INCLUDE_DIR="$PREFIX/include" \
  -DPNG_LIBRARY_RELEASE="$PREFIX/lib/libpng16.a" -DZLIB_LIBRARY_RELEASE="$PREFIX/lib/libz.a" $plugins_off

echo "static deps: all built in $(( $(date +%s) - start )) s" | tee -a "$PREFIX/build-times.txt"
touch "$PREFIX/.done"
