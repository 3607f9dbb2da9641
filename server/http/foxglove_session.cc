#include "server/http/foxglove_session.h"

#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <deque>
#include <map>
#include <random>

#include "server/http/foxglove_protocol.h"
#include "server/http/websocket_options.h"
#include "server/log.h"

namespace ltnav::server::http {
namespace {

namespace beast = boost::beast;
namespace websocket = boost::beast::websocket;
namespace net = boost::asio;

constexpr std::chrono::seconds kStatusPeriod{1};

uint64_t UnixNanos() {
  return static_cast<uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(
          std::chrono::system_clock::now().time_since_epoch())
          .count());
}

std::string NewSessionId() {
  std::random_device random;
  return std::to_string(random()) + std::to_string(random());
}

struct Outgoing {
  bool binary = false;  // data (droppable) when binary, control when text
  std::string bytes;
};

class FoxgloveSession : public runtime::TelemetrySubscriber,
                        public StreamHandle,
                        public std::enable_shared_from_this<FoxgloveSession> {
 public:
  FoxgloveSession(net::ip::tcp::socket&& socket, runtime::TelemetryHub& hub,
                  const api::Router& router, const FoxgloveOptions& options)
      : ws_(std::move(socket)),
        hub_(hub),
        router_(router),
        options_(options),
        status_timer_(ws_.get_executor()) {}

  ~FoxgloveSession() override {
    hub_.Unsubscribe(this);
    if (open_ && options_.metrics)
      options_.metrics->WsClientClosed(api::WsEndpoint::kFoxglove);
  }

  void Start(beast::http::request<beast::http::string_body> request,
             beast::flat_buffer buffer) {
    buffer_ = std::move(buffer);
    ConfigureServerWebSocket(ws_, options_.max_message_bytes,
                             kFoxgloveSubprotocol);
    ws_.async_accept(request,
                     beast::bind_front_handler(&FoxgloveSession::OnAccept,
                                               shared_from_this()));
  }

  // Unadvertises (best effort: a frame written now unless a write is in
  // flight) and closes. Session executor only.
  void Close() override {
    if (open_ && !writing_ && !closed_) {
      beast::error_code ignored;
      ws_.text(true);
      ws_.write(net::buffer(FoxgloveUnadvertise()), ignored);
    }
    closed_ = true;
    status_timer_.cancel();
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().close(ignored);
  }

  void Deliver(
      const std::shared_ptr<const runtime::StreamMessage>& message) override {
    net::post(ws_.get_executor(), [self = shared_from_this(), message] {
      self->OnHubMessage(*message);
    });
  }

 private:
  void OnAccept(beast::error_code ec) {
    if (ec) {
      LTNAV_LOG(kDebug, "foxglove") << "accept: " << ec.message();
      return;
    }
    open_ = true;
    if (options_.metrics)
      options_.metrics->WsClientOpened(api::WsEndpoint::kFoxglove);
    SendControl(FoxgloveServerInfo(NewSessionId(), router_.robot_name()));
    SendControl(FoxgloveAdvertise());
    hub_.Subscribe(shared_from_this());
    ScheduleStatus();
    Read();
  }

  void Read() {
    ws_.async_read(in_, beast::bind_front_handler(&FoxgloveSession::OnRead,
                                                  shared_from_this()));
  }

  void OnRead(beast::error_code ec, std::size_t) {
    if (ec) {  // closed, timed out or too large: the session ends
      status_timer_.cancel();
      return;
    }
    const bool binary = ws_.got_binary();
    const std::string text = beast::buffers_to_string(in_.data());
    in_.consume(in_.size());
    if (binary) {
      SendControl(
          FoxgloveStatus(2,
                         "binary client messages need clientPublish, which "
                         "this server does not offer"));
    } else {
      HandleClientMessage(text);
    }
    Read();
  }

  void HandleClientMessage(const std::string& text) {
    engine::Result<FoxgloveClientMessage> msg =
        ParseFoxgloveClientMessage(text);
    if (!msg) return SendControl(FoxgloveStatus(2, msg.error().message));
    if (msg->op == FoxgloveClientMessage::Op::kUnsubscribe) {
      for (uint32_t id : msg->subscription_ids) subscriptions_.erase(id);
      return;
    }
    for (const auto& [id, channel] : msg->subscriptions) {
      if (!IsFoxgloveChannel(channel)) {
        SendControl(FoxgloveStatus(
            2, "channel " + std::to_string(channel) + " is not advertised"));
        continue;
      }
      if (subscriptions_.contains(id)) {
        SendControl(FoxgloveStatus(
            2, "subscription id " + std::to_string(id) + " is in use"));
        continue;
      }
      bool channel_taken = false;
      for (const auto& [other_id, other_channel] : subscriptions_) {
        if (other_channel == channel) channel_taken = true;
      }
      if (channel_taken) {
        SendControl(FoxgloveStatus(2, "channel " + std::to_string(channel) +
                                          " is already subscribed"));
        continue;
      }
      subscriptions_[id] = channel;
      if (channel == kChannelRoute)
        route_sent_.reset();  // a new subscriber gets the route
    }
  }

  // The subscription id for `channel`, if subscribed.
  std::optional<uint32_t> SubscriptionFor(uint32_t channel) const {
    for (const auto& [id, c] : subscriptions_) {
      if (c == channel) return id;
    }
    return std::nullopt;
  }

  void OnHubMessage(const runtime::StreamMessage& message) {
    if (subscriptions_.empty() || closed_) return;
    const uint64_t now_ns = UnixNanos();
    for (auto& [channel, payload] :
         FoxglovePayloads(message, now_ns, &frames_)) {
      if (std::optional<uint32_t> id = SubscriptionFor(channel)) {
        SendData(FoxgloveMessageData(*id, now_ns, payload));
      }
    }
    SendRouteIfNew(now_ns);
  }

  // The route a repeat drives, once per route (and again for a new
  // subscriber): read from the library through the router, like status.
  void SendRouteIfNew(uint64_t now_ns) {
    const std::optional<uint32_t> id = SubscriptionFor(kChannelRoute);
    if (!id || !frames_.route_id || frames_.route_id == route_sent_) return;
    route_sent_ = frames_.route_id;
    api::Request request;
    request.method = "GET";
    request.target =
        "/api/v1/routes/" + std::to_string(*frames_.route_id) + "/geometry";
    const api::Response geometry = router_.Handle(request);
    if (geometry.status != 200) return;
    if (std::optional<std::string> scene =
            FoxgloveRouteScene(geometry.body, now_ns)) {
      SendData(FoxgloveMessageData(*id, now_ns, *scene));
    }
  }

  // A GET through the router (status, the panorama), as this session's
  // once-a-second data; nullopt unless it answered 200.
  std::optional<std::string> RouterGet(const std::string& target) const {
    api::Request request;
    request.method = "GET";
    request.target = target;
    api::Response response = router_.Handle(request);
    if (response.status != 200) return std::nullopt;
    return std::move(response.body);
  }

  void ScheduleStatus() {
    status_timer_.expires_after(kStatusPeriod);
    status_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (ec || self->closed_) return;
      if (std::optional<uint32_t> id = self->SubscriptionFor(kChannelStatus)) {
        if (std::optional<std::string> status =
                self->RouterGet("/api/v1/status")) {
          self->SendData(FoxgloveMessageData(*id, UnixNanos(), *status));
        }
      }
      // The panorama costs a render: only for a subscriber, once a second.
      if (std::optional<uint32_t> id =
              self->SubscriptionFor(kChannelPanorama)) {
        if (std::optional<std::string> jpeg =
                self->RouterGet("/api/v1/camera/panorama")) {
          const uint64_t now_ns = UnixNanos();
          self->SendData(FoxgloveMessageData(
              *id, now_ns, FoxgloveCompressedImage(*jpeg, now_ns)));
        }
      }
      self->ScheduleStatus();
    });
  }

  void SendControl(std::string text) {
    Enqueue(Outgoing{false, std::move(text)});
  }
  void SendData(std::string bytes) {
    Enqueue(Outgoing{true, std::move(bytes)});
  }

  // Session executor only. Beyond the cap the oldest queued data message
  // goes (never the one being written, never a control message).
  void Enqueue(Outgoing out) {
    if (closed_) return;
    if (queue_.size() >= options_.queue_messages) {
      const size_t first = writing_ ? 1 : 0;
      for (size_t i = first; i < queue_.size(); ++i) {
        if (!queue_[i].binary) continue;
        queue_.erase(queue_.begin() + static_cast<std::ptrdiff_t>(i));
        if (options_.metrics)
          options_.metrics->CountWsDropped(api::WsEndpoint::kFoxglove);
        break;
      }
    }
    queue_.push_back(std::move(out));
    if (!writing_) Write();
  }

  void Write() {
    writing_ = true;
    ws_.binary(queue_.front().binary);
    ws_.async_write(net::buffer(queue_.front().bytes),
                    beast::bind_front_handler(&FoxgloveSession::OnWrite,
                                              shared_from_this()));
  }

  void OnWrite(beast::error_code ec, std::size_t) {
    writing_ = false;
    if (ec) return;
    if (options_.metrics)
      options_.metrics->CountWsSent(api::WsEndpoint::kFoxglove);
    queue_.pop_front();
    if (!queue_.empty() && !closed_) Write();
  }

  websocket::stream<beast::tcp_stream> ws_;
  runtime::TelemetryHub& hub_;
  const api::Router& router_;
  const FoxgloveOptions options_;
  net::steady_timer status_timer_;
  beast::flat_buffer buffer_;
  beast::flat_buffer in_;
  std::map<uint32_t, uint32_t> subscriptions_;  // subscription id → channel id
  FoxgloveFrames frames_;              // for the transforms and the route
  std::optional<int64_t> route_sent_;  // the route last sent on kChannelRoute
  std::deque<Outgoing> queue_;
  bool open_ = false;
  bool writing_ = false;
  bool closed_ = false;
};

}  // namespace

std::weak_ptr<StreamHandle> StartFoxgloveSession(
    net::ip::tcp::socket socket,
    beast::http::request<beast::http::string_body> request,
    beast::flat_buffer buffer, runtime::TelemetryHub& hub,
    const api::Router& router, const FoxgloveOptions& options) {
  auto session = std::make_shared<FoxgloveSession>(std::move(socket), hub,
                                                   router, options);
  session->Start(std::move(request), std::move(buffer));
  return session;
}

}  // namespace ltnav::server::http
