#include "operator_lock.hpp"

#include <cmath>

#include "telerobot/error.hpp"

namespace telerobot::server {
namespace {
OperatorLock::Clock::duration seconds(double s) {
  return std::chrono::duration_cast<OperatorLock::Clock::duration>(std::chrono::duration<double>(s));
}
}  // namespace

LockView OperatorLock::view_locked(Clock::time_point now) const {
  LockView v;
  if (holder_ && now < expires_) {
    v.holder = holder_;
    v.expires_in_s = std::chrono::duration<double>(expires_ - now).count();
  }
  return v;
}

LockView OperatorLock::view() const {
  std::lock_guard lock(mutex_);
  return view_locked(Clock::now());
}

LockView OperatorLock::acquire(const std::string& identity, std::optional<double> lease_s) {
  const double lease = lease_s.value_or(default_lease_s_);
  if (!std::isfinite(lease) || lease <= 0.0 || lease > max_lease_s_)
    throw Error(ErrorKind::invalid, "invalid_field",
                "lease_s must be a number in (0, " + std::to_string(max_lease_s_) + "] seconds");
  LockView v;
  bool changed = false;
  {
    std::lock_guard lock(mutex_);
    const auto now = Clock::now();
    if (holder_ && now < expires_ && *holder_ != identity)
      throw Error(ErrorKind::conflict, "lock_held", "the operator lock is held by " + *holder_);
    changed = !holder_ || now >= expires_ || *holder_ != identity;
    holder_ = identity;
    lease_s_ = lease;
    expires_ = now + seconds(lease);
    v = view_locked(now);
  }
  if (changed) notify(v);
  return v;
}

LockView OperatorLock::release(const std::string& identity) {
  LockView v;
  bool changed = false;
  {
    std::lock_guard lock(mutex_);
    const auto now = Clock::now();
    if (holder_ && now < expires_ && *holder_ != identity)
      throw Error(ErrorKind::conflict, "lock_held", "the operator lock is held by " + *holder_);
    changed = holder_ && now < expires_;
    holder_.reset();
    v = view_locked(now);
  }
  if (changed) notify(v);
  return v;
}

void OperatorLock::require(const std::string& identity) {
  std::lock_guard lock(mutex_);
  const auto now = Clock::now();
  if (!holder_ || now >= expires_)
    throw Error(ErrorKind::conflict, "lock_required", "take the operator lock first (POST /api/v1/lock)");
  if (*holder_ != identity)
    throw Error(ErrorKind::conflict, "lock_held", "the operator lock is held by " + *holder_);
  expires_ = now + seconds(lease_s_);
}

bool OperatorLock::renew_if_holder(const std::string& identity) {
  std::lock_guard lock(mutex_);
  const auto now = Clock::now();
  if (!holder_ || now >= expires_ || *holder_ != identity) return false;
  expires_ = now + seconds(lease_s_);
  return true;
}

void OperatorLock::expire() {
  bool changed = false;
  {
    std::lock_guard lock(mutex_);
    if (holder_ && Clock::now() >= expires_) {
      holder_.reset();
      changed = true;
    }
  }
  if (changed) notify(LockView{});
}

bool RateLimiter::allow(const std::string& key) {
  std::lock_guard lock(mutex_);
  const auto now = std::chrono::steady_clock::now();
  if (buckets_.size() > 10000) buckets_.clear();
  auto [it, fresh] = buckets_.try_emplace(key, Bucket{burst_, now});
  Bucket& b = it->second;
  if (!fresh) {
    b.tokens = std::min(burst_, b.tokens + rate_ * std::chrono::duration<double>(now - b.last).count());
    b.last = now;
  }
  if (b.tokens < 1.0) return false;
  b.tokens -= 1.0;
  return true;
}

}  // namespace telerobot::server
