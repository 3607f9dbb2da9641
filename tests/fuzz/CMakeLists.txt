# libFuzzer targets (tests/README.md "fuzz"). They need clang; the CI preset is
# gcc, where tests/server/parser_fuzz_test.cc runs 10 000 inputs per parser
# instead. To fuzz (instrumenting the server too):
#   CXX=clang++ cmake -B build/fuzz -G Ninja -DLTNAV_FUZZ=ON \
#     -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link,address"
#   cmake --build build/fuzz --target foxglove_message_fuzzer request_fuzzer
#   build/fuzz/tests/fuzz/request_fuzzer -max_total_time=60 -max_len=1024
foreach(name foxglove_message_fuzzer request_fuzzer)
  add_executable(${name} ${name}.cc)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address)
  target_link_libraries(${name} PRIVATE ltnav::server nlohmann_json::nlohmann_json)
endforeach()
