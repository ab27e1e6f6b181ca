#include "connection_registry.hpp"

#include <algorithm>

namespace telerobot::server {

ConnectionSlot::~ConnectionSlot() {
  registry_.release(*this);
}

void ConnectionSlot::set_evict(std::function<void()> evict) {
  std::lock_guard lock(registry_.mutex_);
  evict_ = std::move(evict);
}

std::shared_ptr<ConnectionSlot> ConnectionRegistry::admit(const std::string& address) {
  std::vector<std::function<void()>> evictions;
  std::shared_ptr<ConnectionSlot> slot;
  {
    std::lock_guard lock(mutex_);
    auto count = per_address_open_.find(address);
    if (count != per_address_open_.end() && count->second >= per_address_) {
      ConnectionSlot* victim = oldest_unauthenticated(&address);
      if (!victim) return nullptr;
      take_out(*victim, evictions);
    }
    if (slots_.size() >= total_) {
      ConnectionSlot* victim = oldest_unauthenticated(nullptr);
      if (!victim) return nullptr;
      take_out(*victim, evictions);
    }
    slot.reset(new ConnectionSlot(*this, next_id_++, address));
    slots_.emplace(slot->id_, slot.get());
    ++per_address_open_[address];
  }
  for (auto& evict : evictions)
    if (evict) evict();
  return slot;
}

std::size_t ConnectionRegistry::shrink_total(std::size_t total) {
  std::vector<std::function<void()>> evictions;
  {
    std::lock_guard lock(mutex_);
    total_ = std::max<std::size_t>(1, std::min(total_, total));
    while (slots_.size() > total_) {
      ConnectionSlot* victim = oldest_unauthenticated(nullptr);
      if (!victim) break;
      take_out(*victim, evictions);
    }
  }
  for (auto& evict : evictions)
    if (evict) evict();
  return evictions.size();
}

ConnectionSlot* ConnectionRegistry::oldest_unauthenticated(const std::string* address) const {
  for (const auto& [id, slot] : slots_) {
    if (slot->authenticated()) continue;
    if (address && slot->address_ != *address) continue;
    return slot;
  }
  return nullptr;
}

void ConnectionRegistry::take_out(ConnectionSlot& slot, std::vector<std::function<void()>>& evictions) {
  slots_.erase(slot.id_);
  if (auto it = per_address_open_.find(slot.address_); it != per_address_open_.end() && --it->second == 0)
    per_address_open_.erase(it);
  slot.evicted_ = true;
  evictions.push_back(std::move(slot.evict_));
  slot.evict_ = nullptr;
  evicted_.fetch_add(1, std::memory_order_relaxed);
}

void ConnectionRegistry::release(ConnectionSlot& slot) {
  std::lock_guard lock(mutex_);
  if (slot.evicted_) return;  // already out of the counts
  slots_.erase(slot.id_);
  if (auto it = per_address_open_.find(slot.address_); it != per_address_open_.end() && --it->second == 0)
    per_address_open_.erase(it);
}

std::size_t ConnectionRegistry::open() const {
  std::lock_guard lock(mutex_);
  return slots_.size();
}

std::size_t ConnectionRegistry::open_from(const std::string& address) const {
  std::lock_guard lock(mutex_);
  auto it = per_address_open_.find(address);
  return it == per_address_open_.end() ? 0 : it->second;
}

}  // namespace telerobot::server
