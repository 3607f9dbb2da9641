#include "server/http/websocket_session.h"

#include <boost/asio/post.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <deque>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>

#include "engine/version.h"
#include "server/http/websocket_options.h"
#include "server/log.h"

namespace ltnav::server::http {
namespace {

namespace beast = boost::beast;
namespace websocket = boost::beast::websocket;
namespace net = boost::asio;
using nlohmann::json;

bool KnownTopic(const std::string& topic) {
  for (const char* t : kStreamTopics) {
    if (topic == t) return true;
  }
  return false;
}

class StreamSession : public runtime::TelemetrySubscriber,
                      public StreamHandle,
                      public std::enable_shared_from_this<StreamSession> {
 public:
  StreamSession(net::ip::tcp::socket&& socket, runtime::TelemetryHub& hub,
                const StreamOptions& options)
      : ws_(std::move(socket)), hub_(hub), options_(options) {}

  ~StreamSession() override {
    hub_.Unsubscribe(this);
    if (open_ && options_.metrics)
      options_.metrics->WsClientClosed(api::WsEndpoint::kStream);
  }

  void Start(beast::http::request<beast::http::string_body> request,
             beast::flat_buffer buffer) {
    buffer_ = std::move(buffer);
    ConfigureServerWebSocket(ws_, options_.max_message_bytes);
    ws_.async_accept(request,
                     beast::bind_front_handler(&StreamSession::OnAccept,
                                               shared_from_this()));
  }

  void Close() override {
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().close(ignored);
  }

  // Any thread (the robot loop): hop onto the session's executor.
  void Deliver(
      const std::shared_ptr<const runtime::StreamMessage>& message) override {
    net::post(ws_.get_executor(),
              [self = shared_from_this(), message] { self->Enqueue(message); });
  }

 private:
  void OnAccept(beast::error_code ec) {
    if (ec) {
      LTNAV_LOG(kDebug, "stream") << "accept: " << ec.message();
      return;
    }
    open_ = true;
    if (options_.metrics)
      options_.metrics->WsClientOpened(api::WsEndpoint::kStream);
    subscribed_ = {"telemetry", "events"};
    Send(json{{"type", "hello"},
              {"version", kVersion},
              {"topics", std::vector<std::string>(std::begin(kStreamTopics),
                                                  std::end(kStreamTopics))},
              {"subscribed", subscribed_}});
    hub_.Subscribe(shared_from_this());
    Read();
  }

  void Read() {
    ws_.async_read(in_, beast::bind_front_handler(&StreamSession::OnRead,
                                                  shared_from_this()));
  }

  void OnRead(beast::error_code ec, std::size_t) {
    if (ec) return;  // closed, timed out or a too-large message: session ends
    const std::string text = beast::buffers_to_string(in_.data());
    in_.consume(in_.size());
    HandleClientMessage(text);
    Read();
  }

  void HandleClientMessage(const std::string& text) {
    const json msg = json::parse(text, nullptr, /*allow_exceptions=*/false);
    auto error = [this](const std::string& detail) {
      Send(json{{"type", "error"}, {"detail", detail}});
    };
    if (msg.is_discarded() || !msg.is_object())
      return error("message is not a JSON object");
    const json op = msg.value("op", json());
    if (!op.is_string() || (op != "subscribe" && op != "unsubscribe")) {
      return error("op must be \"subscribe\" or \"unsubscribe\"");
    }
    const json topics = msg.value("topics", json());
    if (!topics.is_array())
      return error("topics must be an array of topic names");
    for (const json& t : topics) {
      if (!t.is_string() || !KnownTopic(t.get<std::string>())) {
        return error("unknown topic " + t.dump());
      }
    }
    if (msg.contains("decimate")) {
      const json& d = msg["decimate"];
      if (!d.is_number_integer() || d.get<int64_t>() < 1 ||
          d.get<int64_t>() > 1000) {
        return error("decimate must be an integer in [1, 1000], got " +
                     d.dump());
      }
      decimate_ = static_cast<int>(d.get<int64_t>());
    }
    for (const json& t : topics) {
      if (op == "subscribe") {
        subscribed_.insert(t.get<std::string>());
      } else {
        subscribed_.erase(t.get<std::string>());
      }
    }
    Send(json{{"type", "subscribed"},
              {"topics", subscribed_},
              {"decimate", decimate_},
              {"dropped", dropped_}});
  }

  // The session's own messages (hello, subscribed, error), stamped with the
  // hub's wall clock as every published one is.
  void Send(json j) {
    j["stamp_unix_ms"] = hub_.NowUnixMillis();
    Enqueue(std::make_shared<const runtime::StreamMessage>(
        runtime::StreamMessage{"control", j.dump()}));
  }

  // Session executor only.
  void Enqueue(const std::shared_ptr<const runtime::StreamMessage>& message) {
    if (message->topic != "control") {
      if (!subscribed_.contains(message->topic)) return;
      if (message->topic == "telemetry" && (telemetry_seen_++ % decimate_) != 0)
        return;
    }
    if (queue_.size() >= options_.queue_messages) {
      // The oldest goes (a slow client never slows others), but not the one
      // being written: its buffer is in use until OnWrite.
      queue_.erase(queue_.begin() + (writing_ && queue_.size() > 1 ? 1 : 0));
      ++dropped_;
      if (options_.metrics)
        options_.metrics->CountWsDropped(api::WsEndpoint::kStream);
    }
    queue_.push_back(message);
    if (!writing_) Write();
  }

  void Write() {
    writing_ = true;
    ws_.text(true);
    ws_.async_write(
        net::buffer(queue_.front()->json),
        beast::bind_front_handler(&StreamSession::OnWrite, shared_from_this()));
  }

  void OnWrite(beast::error_code ec, std::size_t) {
    writing_ = false;
    if (ec) return;
    if (options_.metrics)
      options_.metrics->CountWsSent(api::WsEndpoint::kStream);
    queue_.pop_front();
    if (!queue_.empty()) Write();
  }

  websocket::stream<beast::tcp_stream> ws_;
  runtime::TelemetryHub& hub_;
  const StreamOptions options_;
  beast::flat_buffer buffer_;
  beast::flat_buffer in_;
  std::set<std::string> subscribed_;
  int decimate_ = 1;
  uint64_t telemetry_seen_ = 0;
  uint64_t dropped_ = 0;
  std::deque<std::shared_ptr<const runtime::StreamMessage>> queue_;
  bool writing_ = false;
  bool open_ = false;
};

}  // namespace

std::weak_ptr<StreamHandle> StartStreamSession(
    net::ip::tcp::socket socket,
    beast::http::request<beast::http::string_body> request,
    beast::flat_buffer buffer, runtime::TelemetryHub& hub,
    const StreamOptions& options) {
  auto session =
      std::make_shared<StreamSession>(std::move(socket), hub, options);
  session->Start(std::move(request), std::move(buffer));
  return session;
}

}  // namespace ltnav::server::http
