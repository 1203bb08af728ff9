# Sanitizer builds: -DSTBVH_SANITIZE=address (AddressSanitizer + UndefinedBehaviorSanitizer) or
# -DSTBVH_SANITIZE=thread (ThreadSanitizer). The flags apply to every target (library, Python module,
# C++ tests, tools), so one build directory per sanitizer (`make test-sanitize` uses build-asan/ and
# build-tsan/). Any report stops the program (-fno-sanitize-recover), so a clean run means no report.
set(STBVH_SANITIZE "" CACHE STRING "Sanitizer build: '' | address | thread")
set_property(CACHE STBVH_SANITIZE PROPERTY STRINGS "" address thread)

if(STBVH_SANITIZE STREQUAL "address")
  set(_stbvh_san -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
elseif(STBVH_SANITIZE STREQUAL "thread")
  set(_stbvh_san -fsanitize=thread -fno-omit-frame-pointer)
elseif(NOT STBVH_SANITIZE STREQUAL "")
  message(FATAL_ERROR "STBVH_SANITIZE must be '', 'address' or 'thread', got '${STBVH_SANITIZE}'")
endif()

if(_stbvh_san)
  add_compile_options(${_stbvh_san} -g)
  add_link_options(${_stbvh_san})
  message(STATUS "stbvh: sanitizer build (${STBVH_SANITIZE})")
endif()
