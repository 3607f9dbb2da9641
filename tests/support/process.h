#pragma once

// Test support: run the real `ltnav` binary as a child process, read its
// stdout line by line, and talk HTTP/1.1 to it over loopback with plain
// POSIX sockets (no Beast in tests, so they build fast). The client is the
// product's own (server/client/), the one `ltnav bench server` uses.

#include <string>

#include "server/client/child_process.h"
#include "server/client/http_client.h"

namespace ltnav::test {

using server::client::ChildProcess;
using server::client::ConnectTcp;
using server::client::FormatHttpRequest;
using server::client::HttpRequest;
using server::client::HttpResponse;
using server::client::ParseHttpResponse;
using server::client::PortFromListeningLine;
using server::client::RawExchange;

// The path of the built ltnav binary (LTNAV_BINARY, set by CMake).
std::string LtnavBinary();

}  // namespace ltnav::test
