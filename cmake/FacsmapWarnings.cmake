# INTERFACE targets carrying warnings and sanitizer flags; linked privately by every facsmap target.
add_library(facsmap_warnings INTERFACE)
target_compile_options(facsmap_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wcast-align
    -Woverloaded-virtual -Wnull-dereference -Wformat=2>
  $<$<AND:$<CXX_COMPILER_ID:GNU,Clang>,$<BOOL:${FACSMAP_WERROR}>>:-Werror>)

add_library(facsmap_sanitizers INTERFACE)
set(_san "")
if(FACSMAP_SANITIZE_ADDRESS)
  list(APPEND _san address)
endif()
if(FACSMAP_SANITIZE_UNDEFINED)
  list(APPEND _san undefined)
endif()
if(_san)
  list(JOIN _san "," _san_list)
  target_compile_options(facsmap_sanitizers INTERFACE -fsanitize=${_san_list} -fno-omit-frame-pointer)
  target_link_options(facsmap_sanitizers INTERFACE -fsanitize=${_san_list})
endif()
