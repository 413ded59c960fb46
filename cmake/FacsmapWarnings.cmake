# INTERFACE targets carrying warnings and sanitizer flags; linked privately by every facsmap target. CI builds with
# FACSMAP_WERROR=ON. -Wnull-dereference is not in the set: with GCC 12 at -O2 it reported five null dereferences that
# cannot happen, all inside Eigen and libstdc++ after inlining (Eigen's maxCoeff, std::vector construction).
add_library(facsmap_warnings INTERFACE)
target_compile_options(facsmap_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wcast-align
    -Woverloaded-virtual -Wformat=2>
  # GCC 12 reports overlapping copies inside std::string's operator+ that cannot happen (its PR 105329, fixed in 13).
  $<$<AND:$<CXX_COMPILER_ID:GNU>,$<VERSION_LESS:$<CXX_COMPILER_VERSION>,13>>:-Wno-restrict>
  $<$<AND:$<CXX_COMPILER_ID:GNU,Clang>,$<BOOL:${FACSMAP_WERROR}>>:-Werror>)

add_library(facsmap_sanitizers INTERFACE)
set(_san "")
if(FACSMAP_SANITIZE_ADDRESS)
  list(APPEND _san address)
endif()
if(FACSMAP_SANITIZE_UNDEFINED)
  list(APPEND _san undefined)
endif()
if(FACSMAP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "FACSMAP_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  # Coverage feedback for libFuzzer in every library; the fuzz executables link -fsanitize=fuzzer themselves.
  list(APPEND _san fuzzer-no-link)
endif()
if(_san)
  list(JOIN _san "," _san_list)
  # Every report fails: UBSan would otherwise print and carry on.
  target_compile_options(facsmap_sanitizers INTERFACE -fsanitize=${_san_list} -fno-sanitize-recover=all
                         -fno-omit-frame-pointer)
  target_link_options(facsmap_sanitizers INTERFACE -fsanitize=${_san_list})
endif()
