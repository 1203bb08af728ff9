# The self-contained Python module (issue 19): STBVH_SELF_CONTAINED=ON links OpenImageIO, OpenEXR, Imath, libtiff,
# libpng, libjpeg-turbo, zlib and oneTBB statically from STBVH_DEPS_PREFIX (native/deps/build_static_deps.sh builds
# them there), so that the module needs nothing from the system but glibc (and, while a static C++ runtime is off,
# libstdc++/libgcc_s), exports only PyInit_*, and neither binds to the OIIO, OpenEXR, TBB or Embree an official
# Blender has loaded nor lets Blender bind to its copies:
#   -fvisibility=hidden -fvisibility-inlines-hidden   our code and the headers' inline code: local
#   -Wl,--exclude-libs,ALL                            every symbol taken from a static archive: local
#   -Wl,--version-script=native/python/exports.map     the dynamic symbol table: PyInit_* only
#   -Wl,-Bsymbolic                                     references inside the module bind inside the module
#   -static-libstdc++                                  (STBVH_STATIC_CXX_RUNTIME) no GLIBCXX_/CXXABI_ versions needed;
#                                                      libgcc_s stays shared: GCC 12's static unwinder needs
#                                                      glibc 2.35's _dl_find_object
#   cmake/glibc_compat.cmake                           (STBVH_GLIBC_COMPAT) old glibc symbol versions
# Defines the targets the core links (TBB::tbb, oiio) in place of Debian's shared ones, and
# stbvh_self_contained_module(target) for the module link options.
option(STBVH_STATIC_CXX_RUNTIME "Self-contained module: link libstdc++ statically (hidden)" ON)
option(STBVH_GLIBC_COMPAT "Self-contained module: bind to old glibc symbol versions (cmake/glibc_compat.cmake)" ON)
if(NOT STBVH_DEPS_PREFIX OR NOT EXISTS "${STBVH_DEPS_PREFIX}/.done")
  message(FATAL_ERROR "STBVH_SELF_CONTAINED needs STBVH_DEPS_PREFIX: the prefix native/deps/build_static_deps.sh "
                      "filled (no ${STBVH_DEPS_PREFIX}/.done)")
endif()
get_filename_component(STBVH_DEPS_PREFIX "${STBVH_DEPS_PREFIX}" ABSOLUTE)

add_compile_options(-fvisibility=hidden $<$<COMPILE_LANGUAGE:CXX>:-fvisibility-inlines-hidden>)

find_package(Threads REQUIRED)   # static TBB::tbb links Threads::Threads
find_package(TBB REQUIRED CONFIG PATHS "${STBVH_DEPS_PREFIX}/lib/cmake/TBB" NO_DEFAULT_PATH)
get_target_property(_tbb_location TBB::tbb IMPORTED_LOCATION_RELEASE)
if(NOT _tbb_location MATCHES "\\.a$")
  message(FATAL_ERROR "STBVH_SELF_CONTAINED: TBB::tbb is ${_tbb_location}, not the static archive")
endif()

# The archives in link order (dependents first); one group, so the order of the rest does not matter.
set(_archives OpenImageIO OpenImageIO_Util OpenEXRUtil-* OpenEXR-* OpenEXRCore-* IlmThread-* Iex-* Imath-*
              tiff png16 jpeg z)
set(_libs "")
foreach(_name IN LISTS _archives)
  file(GLOB _found "${STBVH_DEPS_PREFIX}/lib/lib${_name}.a")
  if(NOT _found AND NOT _name MATCHES "OpenEXRUtil")
    message(FATAL_ERROR "STBVH_SELF_CONTAINED: no lib${_name}.a in ${STBVH_DEPS_PREFIX}/lib")
  endif()
  list(APPEND _libs ${_found})
endforeach()
# OpenImageIO's texture system keeps per-thread data in boost::thread_specific_ptr: Boost.Thread's static archive
# (Debian's libboost-thread-dev, position-independent; hidden like the rest by --exclude-libs).
find_library(STBVH_BOOST_THREAD_A NAMES libboost_thread.a REQUIRED)
list(APPEND _libs ${STBVH_BOOST_THREAD_A})
add_library(oiio INTERFACE)
# BEFORE: the prefix's OpenImageIO 2.5 headers, not Debian's 2.4 in /usr/include
target_include_directories(oiio BEFORE INTERFACE "${STBVH_DEPS_PREFIX}/include")
target_link_libraries(oiio INTERFACE -Wl,--start-group ${_libs} -Wl,--end-group ${CMAKE_DL_LIBS} pthread)
message(STATUS "STBVH_SELF_CONTAINED: static OpenImageIO, image libraries and TBB from ${STBVH_DEPS_PREFIX}")

if(STBVH_GLIBC_COMPAT)
  include(${CMAKE_CURRENT_LIST_DIR}/glibc_compat.cmake)
endif()
set(STBVH_EXPORTS_MAP "${CMAKE_CURRENT_LIST_DIR}/../native/python/exports.map")
function(stbvh_self_contained_module target)
  target_link_options(${target} PRIVATE -Wl,--exclude-libs,ALL -Wl,-Bsymbolic -Wl,--as-needed
                      "-Wl,--version-script=${STBVH_EXPORTS_MAP}")
  if(STBVH_STATIC_CXX_RUNTIME)
    target_link_options(${target} PRIVATE -static-libstdc++)
  endif()
  if(STBVH_GLIBC_COMPAT)
    stbvh_glibc_compat_module(${target})
  endif()
  set_property(TARGET ${target} APPEND PROPERTY LINK_DEPENDS "${STBVH_EXPORTS_MAP}")
endfunction()
