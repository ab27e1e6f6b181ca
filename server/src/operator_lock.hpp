#pragma once
// The operator lock: one identity at a time may command; the lease runs out unless
// renewed (any command by the holder renews it). Thread safe.
#include <chrono>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>

namespace telerobot::server {

struct LockView {
  std::optional<std::string> holder;
  double expires_in_s = 0.0;
};

class OperatorLock {
 public:
  using Clock = std::chrono::steady_clock;
  using ChangeHandler = std::function<void(const LockView&)>;  // called without the mutex held

  explicit OperatorLock(double default_lease_s, double max_lease_s)
      : default_lease_s_(default_lease_s), max_lease_s_(max_lease_s) {}
  void on_change(ChangeHandler handler) { on_change_ = std::move(handler); }

  LockView view() const;
  // Takes or renews the lock. Throws Error(conflict, "lock_held") if another holds it,
  // Error(invalid) for a lease outside (0, max_lease_s].
  LockView acquire(const std::string& identity, std::optional<double> lease_s);
  // Releases it; throws Error(conflict, "lock_held") if another holds it. No-op when free.
  LockView release(const std::string& identity);
  // For commands: throws Error(conflict, "lock_required"/"lock_held") unless `identity`
  // holds the lock, and renews the lease.
  void require(const std::string& identity);
  // Renews the lease and answers true when `identity` holds the lock; false otherwise.
  bool renew_if_holder(const std::string& identity);
  // Drops an expired lease; call periodically.
  void expire();

 private:
  LockView view_locked(Clock::time_point now) const;
  void notify(const LockView& v) const {
    if (on_change_) on_change_(v);
  }

  double default_lease_s_, max_lease_s_;
  ChangeHandler on_change_;
  mutable std::mutex mutex_;
  std::optional<std::string> holder_;
  Clock::time_point expires_{};
  double lease_s_ = 0.0;
};

// Token bucket per key (commands per second per identity). Thread safe.
class RateLimiter {
 public:
  RateLimiter(double rate_per_s, double burst) : rate_(rate_per_s), burst_(burst) {}
  bool allow(const std::string& key);

 private:
  struct Bucket {
    double tokens;
    std::chrono::steady_clock::time_point last;
  };
  double rate_, burst_;
  std::mutex mutex_;
  std::map<std::string, Bucket> buckets_;
};

}  // namespace telerobot::server
