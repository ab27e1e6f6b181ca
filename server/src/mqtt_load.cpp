// telerobot-mqtt-load: N MQTT subscribers of one robot's telemetry in one process, for
// scripts/bench-mqtt.sh. Each subscriber checks the telemetry seq for gaps. One thread polls
// every client's socket (libmosquitto's external-loop interface), so the load client itself
// stays cheap next to the broker it measures.
//
//   telerobot-mqtt-load --port P --robot-id ID --subscribers N --seconds S [--host H]
// prints {"subscribers","seconds","connected","received","lost","bytes"} on stdout.
#include <mosquitto.h>
#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace {

struct Subscriber {
  mosquitto* mosq = nullptr;
  bool connected = false;
  bool has_seq = false;
  unsigned long long last_seq = 0;
  unsigned long long received = 0, lost = 0, bytes = 0;
};

std::string g_topic;

void on_connect_subscribe(mosquitto* m, void* obj, int rc) {
  if (rc != 0) return;
  static_cast<Subscriber*>(obj)->connected = true;
  mosquitto_subscribe(m, nullptr, g_topic.c_str(), 0);
}

void on_message(mosquitto*, void* obj, const mosquitto_message* msg) {
  auto* s = static_cast<Subscriber*>(obj);
  ++s->received;
  s->bytes += static_cast<unsigned long long>(msg->payloadlen);
  const char* p = static_cast<const char*>(msg->payload);
  const char* end = p + msg->payloadlen;
  static constexpr char kKey[] = "\"seq\":";
  const char* at = std::search(p, end, kKey, kKey + sizeof(kKey) - 1);
  if (at == end) return;
  const unsigned long long seq = std::strtoull(at + sizeof(kKey) - 1, nullptr, 10);
  if (s->has_seq && seq > s->last_seq + 1) s->lost += seq - s->last_seq - 1;
  s->has_seq = true;
  s->last_seq = seq;
}

}  // namespace

int main(int argc, char** argv) {
  std::string host = "127.0.0.1", robot = "bench";
  int port = 1883, n = 10;
  double seconds = 10;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--host")
      host = v;
    else if (a == "--port")
      port = std::atoi(v.c_str());
    else if (a == "--robot-id")
      robot = v;
    else if (a == "--subscribers")
      n = std::atoi(v.c_str());
    else if (a == "--seconds")
      seconds = std::atof(v.c_str());
    else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    }
  }
  g_topic = "telerobot/" + robot + "/telemetry";
  mosquitto_lib_init();
  std::vector<Subscriber> subs(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    Subscriber& s = subs[static_cast<std::size_t>(i)];
    const std::string id = "load-" + std::to_string(::getpid()) + "-" + std::to_string(i);
    s.mosq = mosquitto_new(id.c_str(), true, &s);
    mosquitto_connect_callback_set(s.mosq, on_connect_subscribe);
    mosquitto_message_callback_set(s.mosq, on_message);
    if (mosquitto_connect(s.mosq, host.c_str(), port, 30) != MOSQ_ERR_SUCCESS) {
      std::fprintf(stderr, "subscriber %d cannot connect\n", i);
      return 1;
    }
  }
  // Connect and subscribe for 3 s, then count for `seconds`.
  std::vector<pollfd> fds(subs.size());
  auto poll_once = [&](int timeout_ms) {
    for (std::size_t i = 0; i < subs.size(); ++i) {
      fds[i].fd = mosquitto_socket(subs[i].mosq);
      fds[i].events = static_cast<short>(POLLIN | (mosquitto_want_write(subs[i].mosq) ? POLLOUT : 0));
      fds[i].revents = 0;
    }
    ::poll(fds.data(), fds.size(), timeout_ms);
    for (std::size_t i = 0; i < subs.size(); ++i) {
      if (fds[i].revents & POLLIN) mosquitto_loop_read(subs[i].mosq, 1);
      if (fds[i].revents & POLLOUT) mosquitto_loop_write(subs[i].mosq, 1);
    }
  };
  using Clock = std::chrono::steady_clock;
  auto last_misc = Clock::now();
  auto misc = [&] {
    if (Clock::now() - last_misc < std::chrono::milliseconds(500)) return;
    last_misc = Clock::now();
    for (auto& s : subs) mosquitto_loop_misc(s.mosq);
  };
  // A fixed 3 s to connect and subscribe, so that the counting window is known to the script.
  const auto setup_end = Clock::now() + std::chrono::seconds(3);
  while (Clock::now() < setup_end) {
    poll_once(20);
    misc();
  }
  for (auto& s : subs) s.received = s.lost = s.bytes = 0, s.has_seq = false;
  const auto end =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  while (Clock::now() < end) {
    poll_once(20);
    misc();
  }
  unsigned long long received = 0, lost = 0, bytes = 0, connected = 0, silent = 0;
  for (auto& s : subs) {
    received += s.received;
    lost += s.lost;
    bytes += s.bytes;
    connected += s.connected;
    silent += s.received == 0;
  }
  std::printf(
      "{\"subscribers\": %d, \"seconds\": %.1f, \"connected\": %llu, \"silent\": %llu, \"received\": %llu, "
      "\"lost\": %llu, \"bytes\": %llu}\n",
      n, seconds, connected, silent, received, lost, bytes);
  for (auto& s : subs) {
    mosquitto_disconnect(s.mosq);
    mosquitto_destroy(s.mosq);
  }
  mosquitto_lib_cleanup();
  return 0;
}
