// Stream messages (the text of WebSocket messages) through the stream handler, for an
// operator holding the lock and for an observer, with a client joined to the hub.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string_view>

#include "fuzz_server.hpp"
#include "stream_hub.hpp"

using namespace telerobot;

namespace {
class NullClient : public server::StreamClient {
 public:
  void send_telemetry(std::shared_ptr<const std::string>) override {}
  void send_message(std::shared_ptr<const std::string>) override {}
  void close() override {}
};
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto& srv = fuzz::FuzzServer::instance();
  static auto client = std::make_shared<NullClient>();
  static const bool joined = (srv.hub().join(client, 50.0), true);
  (void)joined;
  if (size == 0) return 0;
  // The first byte picks who speaks; a 0x1e byte separates several messages on one stream.
  const server::Principal who{data[0] & 1 ? "operator" : "observer",
                              data[0] & 1 ? server::Role::operator_ : server::Role::observer,
                              false,
                              {}};
  std::string_view rest(reinterpret_cast<const char*>(data) + 1, size - 1);
  for (int n = 0; n < 8 && !rest.empty(); ++n) {
    const auto cut = rest.find('\x1e');
    const std::string_view text = rest.substr(0, cut);
    const std::string reply = srv.api().handle_stream_message(who, 7, client.get(), text);
    if (!reply.empty()) {
      const auto parsed = nlohmann::json::parse(reply, nullptr, false);
      fuzz::expect(!parsed.is_discarded() && parsed.is_object() && parsed.contains("type"),
                   "a stream reply that is not a JSON message", reply);
      fuzz::expect(!(parsed["type"] == "error" && parsed["error"]["code"] == "internal"),
                   "an internal error on a stream message", reply);
    }
    srv.controller().step(2);
    rest = cut == std::string_view::npos ? std::string_view() : rest.substr(cut + 1);
  }
  srv.settle();
  return 0;
}
