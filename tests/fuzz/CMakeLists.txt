# libFuzzer targets, each with AddressSanitizer and UndefinedBehaviorSanitizer (scripts/fuzz.sh).
# The property under test: any bytes end in a protocol::Problem (a 4xx) or success; a crash, a
# sanitizer report, an escaping exception or an allocation past libFuzzer's limit is a finding.
foreach(target fuzz_gltf fuzz_bundle fuzz_query fuzz_stream_message)
  add_executable(${target} ${target}.cpp)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${target} PRIVATE showroom_parsers showroom_scene showroom_protocol)
endforeach()
