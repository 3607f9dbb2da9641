// libFuzzer target: a Foxglove client's text message, and hub messages
// turned into channel payloads (server/http/foxglove_protocol.h). Built with
// -DLTNAV_FUZZ=ON and clang (tests/fuzz/CMakeLists.txt); nothing may crash,
// throw or leak.

#include <cstddef>
#include <cstdint>
#include <string>

#include "server/http/foxglove_protocol.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  (void)ltnav::server::http::ParseFoxgloveClientMessage(text);
  for (const char* topic : {"telemetry", "truth", "events"}) {
    (void)ltnav::server::http::FoxglovePayloads(
        ltnav::server::runtime::StreamMessage{topic, text}, 1);
  }
  return 0;
}
