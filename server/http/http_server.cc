#include "server/http/http_server.h"

#include <atomic>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <list>
#include <memory>
#include <string>
#include <utility>

#include "server/api/auth.h"
#include "server/api/problem.h"
#include "server/api/request_guard.h"
#include "server/http/foxglove_protocol.h"
#include "server/http/foxglove_session.h"
#include "server/http/security_headers.h"
#include "server/http/websocket_session.h"
#include "server/log.h"

namespace ltnav::server::http {
namespace {

namespace beast = boost::beast;
namespace bhttp = boost::beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;

constexpr char kServerName[] = "ltnav";
constexpr char kStreamPath[] = "/api/v1/stream";
constexpr char kFoxglovePath[] = "/api/v1/foxglove";

// True when the comma-separated Sec-WebSocket-Protocol offer has `wanted`.
bool OffersSubprotocol(std::string_view offer, std::string_view wanted) {
  while (!offer.empty()) {
    const size_t comma = offer.find(',');
    std::string_view item = offer.substr(0, comma);
    while (!item.empty() && item.front() == ' ') item.remove_prefix(1);
    while (!item.empty() && item.back() == ' ') item.remove_suffix(1);
    if (item == wanted) return true;
    if (comma == std::string_view::npos) break;
    offer.remove_prefix(comma + 1);
  }
  return false;
}

// The request as the API layer sees it (no Beast types).
api::Request ToApiRequest(const bhttp::request<bhttp::string_body>& req) {
  api::Request request;
  request.method = std::string(req.method_string());
  request.target = std::string(req.target());
  request.content_type = std::string(req[bhttp::field::content_type]);
  request.body = req.body();
  for (const auto& field : req) {
    request.headers.emplace_back(std::string(field.name_string()),
                                 std::string(field.value()));
  }
  return request;
}

}  // namespace

class Session;

struct HttpServer::Impl : std::enable_shared_from_this<HttpServer::Impl> {
  Impl(const Options& o, const api::Router& r, runtime::TelemetryHub* h)
      : options(o),
        guard(o.guard),
        router(r),
        hub(h),
        acceptor(ioc),
        signals(ioc),
        drain_timer(ioc) {}

  void Accept();
  void BeginShutdown();
  void CloseAll();
  void CheckDrained();

  Options options;
  const api::RequestGuard guard;
  const api::Router& router;
  runtime::TelemetryHub* hub;
  net::io_context ioc{1};
  tcp::acceptor acceptor;
  net::signal_set signals;
  net::steady_timer drain_timer;
  int bound_port = 0;
  bool stopping = false;    // io thread only
  bool destroying = false;  // set by CloseAll: run to completion, no stop
  int active = 0;           // live sessions, io thread only
  std::list<std::weak_ptr<Session>> sessions;      // io thread only
  std::list<std::weak_ptr<StreamHandle>> streams;  // io thread only
};

// One HTTP connection: read a request, answer it, repeat while keep-alive.
// Lives on the server's io thread; owned by its own completion handlers.
class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket&& socket, std::shared_ptr<HttpServer::Impl> server)
      : stream_(std::move(socket)), server_(std::move(server)) {
    if (server_->options.metrics) server_->options.metrics->ConnectionOpened();
  }

  ~Session() {
    if (server_->options.metrics) server_->options.metrics->ConnectionClosed();
    --server_->active;
    server_->CheckDrained();
  }

  void Start() { ReadRequest(); }

  // Closes the connection if it is waiting for a request; a request being
  // answered finishes first and then closes (see OnWrite).
  void CloseIfIdle() {
    if (!busy_) ForceClose();
  }

  void ForceClose() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
    stream_.socket().close(ec);
  }

 private:
  void ReadRequest() {
    parser_.emplace();
    parser_->body_limit(
        static_cast<std::uint64_t>(server_->options.body_limit_bytes));
    parser_->header_limit(
        static_cast<std::uint32_t>(server_->options.header_limit_bytes));
    method_ = "other";
    stream_.expires_after(server_->options.read_timeout);
    bhttp::async_read(
        stream_, buffer_, *parser_,
        beast::bind_front_handler(&Session::OnRead, shared_from_this()));
  }

  void OnRead(beast::error_code ec, std::size_t) {
    if (ec == bhttp::error::end_of_stream) return Close();
    if (parser_->is_header_done())
      method_ = std::string(parser_->get().method_string());
    if (ec == bhttp::error::header_limit) {
      return Reply(
          api::ProblemResponse(
              431, "header-too-large", "Request header fields too large",
              "request line and headers exceed " +
                  std::to_string(server_->options.header_limit_bytes) +
                  " bytes"),
          /*keep_alive=*/false);
    }
    if (ec == bhttp::error::body_limit) {
      return Reply(
          api::ProblemResponse(
              413, "payload-too-large", "Payload too large",
              "request body exceeds " +
                  std::to_string(server_->options.body_limit_bytes) + " bytes"),
          /*keep_alive=*/false);
    }
    if (ec == beast::error::timeout || ec == net::error::operation_aborted ||
        ec == net::error::bad_descriptor) {
      return;
    }
    if (ec) {
      LTNAV_LOG(kDebug, "http") << "read: " << ec.message();
      // A malformed request still gets an answer it can read.
      if (ec.category() ==
          bhttp::make_error_code(bhttp::error::bad_target).category()) {
        return Reply(api::ProblemResponse(400, "bad-request", "Bad request",
                                          ec.message()),
                     /*keep_alive=*/false);
      }
      return;
    }
    busy_ = true;
    const auto& req = parser_->get();
    if (beast::websocket::is_upgrade(req)) return Upgrade();
    const api::Request request = ToApiRequest(req);
    const bool head = req.method() == bhttp::verb::head;

    api::Response response;
    try {
      // A browser-borne request is refused before it has any effect.
      if (std::optional<api::RequestGuard::Decision> refused =
              server_->guard.Check(request, PeerAddress())) {
        CountRefusal(*refused, request);
        response = std::move(refused->response);
      } else {
        response = server_->router.Handle(request);
      }
    } catch (const std::exception& e) {
      // A handler bug must not take the robot's server down with it.
      LTNAV_LOG(kError, "http")
          << request.method << " " << request.path() << " threw: " << e.what();
      response = api::ProblemResponse(500, "internal", "Internal error",
                                      "the request failed inside the server");
    }
    LTNAV_LOG(kDebug, "http")
        << request.method << " " << request.target << " -> " << response.status;
    Reply(std::move(response), req.keep_alive() && !server_->stopping, head);
  }

  // Hands the connection to a stream or Foxglove session, or answers why
  // not: unknown path, foreign Origin, no token or ticket, too many clients,
  // Foxglove without its subprotocol.
  void Upgrade() {
    const auto& req = parser_->get();
    const std::string target(req.target());
    const std::string path = target.substr(0, target.find('?'));
    const std::string query = path.size() < target.size()
                                  ? target.substr(path.size() + 1)
                                  : std::string();
    const bool foxglove = path == kFoxglovePath;
    if ((path != kStreamPath && !foxglove) || server_->hub == nullptr) {
      return Reply(api::ProblemResponse(404, "not-found", "Not found",
                                        "no WebSocket endpoint at " + path),
                   /*keep_alive=*/false);
    }
    const api::Request request = ToApiRequest(req);
    if (std::optional<api::RequestGuard::Decision> refused =
            server_->guard.CheckHandshake(request, PeerAddress())) {
      CountRefusal(*refused, request);
      return Reply(std::move(refused->response), /*keep_alive=*/false);
    }
    if (api::Authenticator* auth = server_->router.authenticator()) {
      if (std::optional<api::Response> refused = auth->CheckHandshake(
              std::string(req[bhttp::field::authorization]), query)) {
        LTNAV_LOG(kWarn, "stream")
            << "refused an unauthenticated handshake on " << path;
        return Reply(*std::move(refused), /*keep_alive=*/false);
      }
    }
    server_->streams.remove_if([](const auto& w) { return w.expired(); });
    if (static_cast<int>(server_->streams.size()) >=
        server_->options.max_ws_clients) {
      api::Response busy = api::ProblemResponse(
          503, "too-many-clients", "Too many clients",
          "max_ws_clients " + std::to_string(server_->options.max_ws_clients) +
              " WebSocket clients are connected");
      busy.headers.emplace_back("Retry-After", "5");
      return Reply(std::move(busy), /*keep_alive=*/false);
    }
    if (foxglove && !OffersSubprotocol(
                        std::string(req[bhttp::field::sec_websocket_protocol]),
                        kFoxgloveSubprotocol)) {
      return Reply(api::ProblemResponse(
                       400, "subprotocol-required", "Subprotocol required",
                       std::string("offer Sec-WebSocket-Protocol: ") +
                           kFoxgloveSubprotocol),
                   /*keep_alive=*/false);
    }
    if (server_->options.metrics)
      server_->options.metrics->CountRequest("GET", 101);
    std::weak_ptr<StreamHandle> stream;
    if (foxglove) {
      FoxgloveOptions fo;
      fo.max_message_bytes =
          static_cast<size_t>(server_->options.ws_message_limit_bytes);
      fo.metrics = server_->options.metrics;
      stream = StartFoxgloveSession(stream_.release_socket(),
                                    parser_->release(), std::move(buffer_),
                                    *server_->hub, server_->router, fo);
    } else {
      StreamOptions so;
      so.max_message_bytes =
          static_cast<size_t>(server_->options.ws_message_limit_bytes);
      so.metrics = server_->options.metrics;
      stream = StartStreamSession(stream_.release_socket(), parser_->release(),
                                  std::move(buffer_), *server_->hub, so);
    }
    server_->streams.push_back(std::move(stream));
  }

  std::string PeerAddress() const {
    beast::error_code ec;
    const tcp::endpoint peer = stream_.socket().remote_endpoint(ec);
    return ec ? std::string() : peer.address().to_string();
  }

  void CountRefusal(const api::RequestGuard::Decision& refused,
                    const api::Request& request) {
    const bool host = refused.reason == api::RequestGuard::Refusal::kHost;
    LTNAV_LOG(kWarn, "http")
        << "refused " << request.method << " " << request.path()
        << (host ? " for host " + request.header("Host")
                 : " from origin " + request.header("Origin") +
                       request.header("Sec-Fetch-Site"));
    if (server_->options.metrics) {
      server_->options.metrics->CountGuardRefusal(host ? "host" : "origin");
    }
  }

  void Reply(api::Response response, bool keep_alive, bool head = false) {
    busy_ = true;
    if (server_->options.metrics)
      server_->options.metrics->CountRequest(method_, response.status);
    auto res = std::make_shared<bhttp::response<bhttp::string_body>>(
        static_cast<bhttp::status>(response.status), 11);
    res->set(bhttp::field::server, kServerName);
    res->set(bhttp::field::content_type, response.content_type);
    for (const auto& [name, value] : response.headers) res->set(name, value);
    for (const HeaderField& field : kSecurityHeaders) {
      if (res->find(field.name) == res->end())
        res->set(field.name, field.value);
    }
    res->keep_alive(keep_alive);
    const std::size_t length = response.body.size();
    if (!head) res->body() = std::move(response.body);
    res->content_length(length);
    response_ = res;
    stream_.expires_after(server_->options.read_timeout);
    bhttp::async_write(stream_, *res,
                       beast::bind_front_handler(
                           &Session::OnWrite, shared_from_this(), keep_alive));
  }

  void OnWrite(bool keep_alive, beast::error_code ec, std::size_t) {
    busy_ = false;
    response_.reset();
    if (ec) {
      LTNAV_LOG(kDebug, "http") << "write: " << ec.message();
      return;
    }
    if (!keep_alive || server_->stopping) return Close();
    ReadRequest();
  }

  void Close() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
  }

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  std::optional<bhttp::request_parser<bhttp::string_body>> parser_;
  std::shared_ptr<void> response_;
  bool busy_ = false;
  std::string method_ = "other";  // of the request being answered, for metrics
  std::shared_ptr<HttpServer::Impl> server_;
};

void HttpServer::Impl::Accept() {
  acceptor.async_accept(
      net::make_strand(ioc),
      [self = shared_from_this()](beast::error_code ec, tcp::socket socket) {
        if (ec) {
          if (ec != net::error::operation_aborted) {
            LTNAV_LOG(kWarn, "http") << "accept: " << ec.message();
          }
          if (self->stopping) return;
          return self->Accept();
        }
        if (self->stopping) return;
        if (self->active >= self->options.max_connections) {
          LTNAV_LOG(kWarn, "http")
              << "refusing a connection: " << self->active
              << " open, max_connections " << self->options.max_connections;
          if (self->options.metrics)
            self->options.metrics->CountConnectionRefused();
          beast::error_code ignored;
          socket.close(ignored);
          return self->Accept();
        }
        ++self->active;
        auto session = std::make_shared<Session>(std::move(socket), self);
        // Drop the registry's dead entries as we go: it stays O(live).
        self->sessions.remove_if(
            [](const std::weak_ptr<Session>& w) { return w.expired(); });
        self->sessions.push_back(session);
        session->Start();
        self->Accept();
      });
}

void HttpServer::Impl::BeginShutdown() {
  if (stopping) return;
  stopping = true;
  LTNAV_LOG(kInfo, "http") << "shutting down";
  beast::error_code ec;
  acceptor.close(ec);
  signals.cancel(ec);
  for (const std::weak_ptr<Session>& w : sessions) {
    if (std::shared_ptr<Session> s = w.lock()) s->CloseIfIdle();
  }
  for (const std::weak_ptr<StreamHandle>& w : streams) {
    if (std::shared_ptr<StreamHandle> s = w.lock()) s->Close();
  }
  drain_timer.expires_after(options.shutdown_timeout);
  drain_timer.async_wait([self = shared_from_this()](beast::error_code e) {
    if (e) return;
    LTNAV_LOG(kWarn, "http")
        << "shutdown timeout: " << self->active << " connections cut";
    self->ioc.stop();
  });
  CheckDrained();
}

void HttpServer::Impl::CloseAll() {
  stopping = true;
  destroying = true;
  beast::error_code ec;
  acceptor.close(ec);
  signals.cancel(ec);
  drain_timer.cancel();
  for (const std::weak_ptr<Session>& w : sessions) {
    if (std::shared_ptr<Session> s = w.lock()) s->ForceClose();
  }
  for (const std::weak_ptr<StreamHandle>& w : streams) {
    if (std::shared_ptr<StreamHandle> s = w.lock()) s->Close();
  }
}

void HttpServer::Impl::CheckDrained() {
  if (stopping && !destroying && active == 0) ioc.stop();
}

HttpServer::HttpServer(const Options& options, const api::Router& router,
                       runtime::TelemetryHub* hub)
    : impl_(std::make_shared<Impl>(options, router, hub)) {}

HttpServer::~HttpServer() {
  // Pending handlers own sessions, and sessions own the Impl: cancel every
  // operation and let the handlers finish so that all of it is released.
  impl_->CloseAll();
  impl_->ioc.restart();
  impl_->ioc.run();
}

engine::Status HttpServer::Listen() {
  beast::error_code ec;
  const net::ip::address address =
      net::ip::make_address(impl_->options.address, ec);
  if (ec) {
    return engine::InvalidArgument(
        "address '" + impl_->options.address + "' is not an IP address",
        "/address");
  }
  const tcp::endpoint endpoint(
      address, static_cast<unsigned short>(impl_->options.port));
  const std::string where =
      impl_->options.address + ":" + std::to_string(impl_->options.port);
  impl_->acceptor.open(endpoint.protocol(), ec);
  if (!ec)
    impl_->acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) impl_->acceptor.bind(endpoint, ec);
  if (!ec) impl_->acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec) {
    return engine::Unavailable("cannot listen on " + where + ": " +
                               ec.message());
  }
  impl_->bound_port = impl_->acceptor.local_endpoint().port();
  // What this server answers, at debug level: the route table as registered
  // and the two WebSocket endpoints this layer serves itself. The contract
  // test compares these lines with proto/openapi.yaml's paths.
  for (const api::RouteEntry& r : impl_->router.routes().List()) {
    LTNAV_LOG(kDebug, "http") << "route " << r.method << " " << r.pattern;
  }
  if (impl_->hub != nullptr) {
    LTNAV_LOG(kDebug, "http") << "route GET " << kStreamPath << " (WebSocket)";
    LTNAV_LOG(kDebug, "http")
        << "route GET " << kFoxglovePath << " (WebSocket)";
  }
  return {};
}

std::string HttpServer::url() const {
  const bool v6 = impl_->options.address.find(':') != std::string::npos;
  const std::string host =
      v6 ? "[" + impl_->options.address + "]" : impl_->options.address;
  return "http://" + host + ":" + std::to_string(impl_->bound_port);
}

int HttpServer::bound_port() const { return impl_->bound_port; }

void HttpServer::CatchSignals() {
  impl_->signals.add(SIGINT);
  impl_->signals.add(SIGTERM);
  impl_->signals.async_wait(
      [self = impl_](beast::error_code ec, int signal_number) {
        if (ec) return;
        LTNAV_LOG(kInfo, "http") << "signal " << signal_number;
        self->BeginShutdown();
      });
}

void HttpServer::Run() {
  impl_->Accept();
  impl_->ioc.run();
}

void HttpServer::Stop() {
  net::post(impl_->ioc, [self = impl_] { self->BeginShutdown(); });
}

void HttpServer::Post(std::function<void()> task) {
  net::post(impl_->ioc, std::move(task));
}

}  // namespace ltnav::server::http
