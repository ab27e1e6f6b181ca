#include "stream_hub.hpp"

#include <algorithm>
#include <boost/asio/post.hpp>
#include <cmath>

#include "metrics.hpp"
#include "send_batch.hpp"
#include "telerobot/wire/json_io.hpp"

namespace telerobot::server {

StreamHub::StreamHub(boost::asio::any_io_executor executor, double control_rate_hz, double flush_interval_s,
                     Metrics& metrics, double min_rate_hz)
    : strand_(boost::asio::make_strand(executor)),
      control_rate_hz_(control_rate_hz),
      flush_interval_s_(flush_interval_s),
      min_rate_hz_(std::min(min_rate_hz, control_rate_hz)),
      metrics_(metrics) {}

unsigned StreamHub::divisor_for(double rate_hz) const {
  // Clamped before dividing: a rate of 1e-300 must not overflow the divisor.
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz)) rate_hz = min_rate_hz_;
  rate_hz = std::clamp(rate_hz, min_rate_hz_, control_rate_hz_);
  return std::max(1u, static_cast<unsigned>(std::lround(control_rate_hz_ / rate_hz)));
}

double StreamHub::join(const std::shared_ptr<StreamClient>& client, double rate_hz, std::string session) {
  const unsigned d = divisor_for(rate_hz);
  std::lock_guard lock(mutex_);
  members_.push_back(Member{client, client.get(), d, std::move(session)});
  member_count_.store(members_.size());
  changed();
  return control_rate_hz_ / d;
}

void StreamHub::close_session(const std::string& session) {
  if (session.empty()) return;
  std::vector<std::shared_ptr<StreamClient>> clients;
  {
    std::lock_guard lock(mutex_);
    for (const auto& m : members_)
      if (m.session == session)
        if (auto c = m.client.lock()) clients.push_back(std::move(c));
  }
  for (const auto& c : clients) c->close();
}

double StreamHub::set_rate(const StreamClient* client, double rate_hz) {
  const unsigned d = divisor_for(rate_hz);
  std::lock_guard lock(mutex_);
  for (auto& m : members_)
    if (m.key == client) m.divisor = d;
  changed();
  return control_rate_hz_ / d;
}

void StreamHub::leave(const StreamClient* client) {
  std::lock_guard lock(mutex_);
  std::erase_if(members_, [&](const Member& m) { return m.key == client; });
  member_count_.store(members_.size());
}

void StreamHub::changed() {
  changed_.store(true);
  due_cycle_.store(0);
}

std::size_t StreamHub::size() const {
  std::lock_guard lock(mutex_);
  return members_.size();
}

void StreamHub::on_samples(std::span<const control::TelemetrySample> samples) {
  if (samples.empty()) return;
  metrics_.telemetry_samples_in += samples.size();
  if (member_count_.load() == 0) {
    gathered_.clear();  // nobody to send them to
    return;
  }
  gathered_.insert(gathered_.end(), samples.begin(), samples.end());
  if (gathered_.back().cycle < due_cycle_.load() && gathered_.size() < kMaxGathered) return;
  auto batch = std::make_shared<std::vector<control::TelemetrySample>>(std::move(gathered_));
  gathered_.clear();
  gathered_.reserve(64);
  boost::asio::post(strand_, [this, batch] { process(*batch); });
}

void StreamHub::process(const std::vector<control::TelemetrySample>& batch) {
  // The rate classes in use; the clients themselves are looked up only when a class flushes
  // (once per flush interval, not once per batch from the controller).
  std::vector<unsigned> divisors;
  changed_.store(false);
  {
    std::lock_guard lock(mutex_);
    for (const auto& m : members_)
      if (std::find(divisors.begin(), divisors.end(), m.divisor) == divisors.end())
        divisors.push_back(m.divisor);
  }
  std::erase_if(classes_, [&](const auto& kv) {
    return std::find(divisors.begin(), divisors.end(), kv.first) == divisors.end();
  });
  if (divisors.empty()) return;
  const auto flush_cycles_base =
      std::max<uint64_t>(1, static_cast<uint64_t>(std::llround(flush_interval_s_ * control_rate_hz_)));
  // Each sample serialized at most once, into one buffer: sample i is text_[spans_[i]].
  text_.clear();
  spans_.assign(batch.size(), {0, 0});
  uint64_t due = UINT64_MAX;
  for (const unsigned d : divisors) {
    RateClass& rc = classes_[d];
    // A message per flush window; the window is a whole number of the class's samples.
    const uint64_t flush_cycles = std::max<uint64_t>(d, (flush_cycles_base + d - 1) / d * d);
    for (std::size_t i = 0; i < batch.size(); ++i) {
      const uint64_t cycle = batch[i].cycle;
      if (cycle % d != 0) continue;
      const uint64_t window = cycle / flush_cycles;
      if (rc.has_pending && window != rc.window) flush(d, rc);
      auto& [begin, end] = spans_[i];
      if (begin == end) {
        begin = text_.size();
        wire::append_json(batch[i], text_);
        end = text_.size();
      }
      if (rc.has_pending) rc.pending += ',';
      rc.pending.append(text_, begin, end - begin);
      rc.has_pending = true;
      rc.window = window;
    }
    // Send as soon as the window's last cycle is in rather than waiting for the next batch.
    if (rc.has_pending && (batch.back().cycle + 1) / flush_cycles != rc.window) flush(d, rc);
    // The last cycle of the window the next sample falls in.
    const uint64_t next = batch.back().cycle + 1;
    due = std::min(due, (next / flush_cycles + 1) * flush_cycles - 1);
  }
  due_cycle_.store(due);
  if (changed_.load()) due_cycle_.store(0);  // a join or rate change since the snapshot above
}

void StreamHub::flush(unsigned divisor, RateClass& rc) {
  // One text per batch and class, shared by every client of the class; each session writes
  // its own seq in front of it.
  auto samples = std::make_shared<std::string>();
  samples->reserve(rc.pending.size() + 2);
  *samples += '[';
  *samples += rc.pending;
  *samples += ']';
  rc.pending.clear();
  rc.has_pending = false;
  std::shared_ptr<const std::string> shared = std::move(samples);
  {
    std::lock_guard lock(mutex_);
    for (const auto& m : members_)
      if (m.divisor == divisor)
        if (auto c = m.client.lock()) flush_clients_.push_back(std::move(c));
  }
  if (sends_ != nullptr) sends_->flush_coming();
  for (const auto& c : flush_clients_) c->send_telemetry(shared);
  flush_clients_.clear();  // holds no session past its send
  if (sends_ != nullptr) sends_->kick();
}

void StreamHub::broadcast(std::string message) {
  auto shared = std::make_shared<const std::string>(std::move(message));
  std::vector<std::shared_ptr<StreamClient>> clients;
  {
    std::lock_guard lock(mutex_);
    for (const auto& m : members_)
      if (auto c = m.client.lock()) clients.push_back(std::move(c));
  }
  for (const auto& c : clients) c->send_message(shared);
}

void StreamHub::close_all() {
  std::vector<std::shared_ptr<StreamClient>> clients;
  {
    std::lock_guard lock(mutex_);
    for (const auto& m : members_)
      if (auto c = m.client.lock()) clients.push_back(std::move(c));
  }
  for (const auto& c : clients) c->close();
}

}  // namespace telerobot::server
