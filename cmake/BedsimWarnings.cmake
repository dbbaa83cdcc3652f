# Warning and sanitizer flags for bedsim's own targets (not for generated Protobuf code).
function(bedsim_target_options target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                           -Wno-sign-conversion)
  if(BEDSIM_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  bedsim_sanitize(${target})
endfunction()

function(bedsim_sanitize target)
  if(BEDSIM_FUZZ)
    # Coverage for libFuzzer in everything the fuzz targets link (tests/fuzz), and the sanitizers.
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link,address,undefined
                                             -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  elseif(BEDSIM_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer
                                             -fno-sanitize-recover=undefined)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
endfunction()
