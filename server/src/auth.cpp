#include "auth.hpp"

#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/rand.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>

#include "telerobot/error.hpp"

namespace telerobot::server {

const char* to_string(Role role) noexcept {
  return role == Role::operator_ ? "operator" : "observer";
}

std::string random_hex(std::size_t bytes) {
  std::vector<unsigned char> buf(bytes);
  if (RAND_bytes(buf.data(), static_cast<int>(buf.size())) != 1)
    throw Error(ErrorKind::internal, "random_failed", "the system random generator failed");
  static const char* kHex = "0123456789abcdef";
  std::string out;
  for (unsigned char b : buf) {
    out += kHex[b >> 4];
    out += kHex[b & 15];
  }
  return out;
}

std::string sha256(const std::string& text) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  EVP_Digest(text.data(), text.size(), md, &len, EVP_sha256(), nullptr);
  return std::string(reinterpret_cast<const char*>(md), len);
}

namespace {

// Token file: {"tokens": [{"identity": "alice", "role": "operator", "token": "..."}]}
std::vector<TokenEntry> load_token_file(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw Error(ErrorKind::invalid, "bad_config", "cannot open token file " + file.string());
  std::vector<TokenEntry> out;
  try {
    auto doc = nlohmann::json::parse(in);
    for (const auto& t : doc.at("tokens")) {
      TokenEntry e;
      e.identity = t.at("identity").get<std::string>();
      const auto role = t.at("role").get<std::string>();
      if (role != "operator" && role != "observer")
        throw std::runtime_error("role must be operator or observer");
      e.role = role == "operator" ? Role::operator_ : Role::observer;
      e.token = t.at("token").get<std::string>();
      if (e.token.size() < Auth::kMinTokenLength)
        throw std::runtime_error("token of " + e.identity + " is shorter than " +
                                 std::to_string(Auth::kMinTokenLength) + " characters");
      out.push_back(std::move(e));
    }
  } catch (const std::exception& e) {
    throw Error(ErrorKind::invalid, "bad_config", "token file " + file.string() + ": " + e.what());
  }
  return out;
}

std::optional<std::string> cookie_value(const std::string& header) {
  const std::string key = std::string(Auth::kCookieName) + "=";
  std::size_t pos = 0;
  while (pos < header.size()) {
    while (pos < header.size() && (header[pos] == ' ' || header[pos] == ';')) ++pos;
    std::size_t end = header.find(';', pos);
    if (end == std::string::npos) end = header.size();
    if (header.compare(pos, key.size(), key) == 0)
      return header.substr(pos + key.size(), end - pos - key.size());
    pos = end;
  }
  return std::nullopt;
}

}  // namespace

Auth::Auth(const std::filesystem::path& token_file, double session_ttl_s, int failures_per_minute,
           std::size_t max_sessions)
    : session_ttl_s_(session_ttl_s), failures_per_minute_(failures_per_minute), max_sessions_(max_sessions) {
  auto from_env = [&](const char* name, const char* identity, Role role) {
    const char* value = std::getenv(name);
    if (!value || !*value) return;
    if (std::strlen(value) < kMinTokenLength)
      throw Error(ErrorKind::invalid, "bad_config",
                  std::string(name) + " is shorter than " + std::to_string(kMinTokenLength) +
                      " characters; use a long random token (e.g. openssl rand -hex 24)");
    tokens_.push_back({identity, role, value});
  };
  from_env("TELEROBOT_OPERATOR_TOKEN", "operator", Role::operator_);
  from_env("TELEROBOT_OBSERVER_TOKEN", "observer", Role::observer);
  if (!token_file.empty()) {
    auto more = load_token_file(token_file);
    tokens_.insert(tokens_.end(), more.begin(), more.end());
  }
  auto op =
      std::find_if(tokens_.begin(), tokens_.end(), [](const auto& t) { return t.role == Role::operator_; });
  if (op == tokens_.end()) {
    generated_ = random_hex(24);
    tokens_.push_back({"operator", Role::operator_, *generated_});
    op = std::prev(tokens_.end());
  }
  console_token_ = op->token;
  for (const auto& t : tokens_) digests_.push_back(sha256(t.token));
}

std::optional<Principal> Auth::check_token(const std::string& token) const {
  // Compare fixed-size digests with CRYPTO_memcmp and visit every entry, so neither the
  // token's length nor the position of a match shows in the timing.
  const std::string d = sha256(token);
  std::optional<Principal> found;
  for (std::size_t i = 0; i < digests_.size(); ++i) {
    const bool eq = CRYPTO_memcmp(d.data(), digests_[i].data(), d.size()) == 0;
    if (eq && !found) found = Principal{tokens_[i].identity, tokens_[i].role, false};
  }
  return found;
}

std::optional<Principal> Auth::check_cookie_header(const std::string& cookie_header) {
  auto value = cookie_value(cookie_header);
  if (!value || value->empty()) return std::nullopt;
  const std::string key = sha256(*value);
  std::lock_guard lock(mutex_);
  auto it = sessions_.find(key);
  if (it == sessions_.end()) return std::nullopt;
  if (Clock::now() > it->second.expires) {
    sessions_.erase(it);
    return std::nullopt;
  }
  Principal p = it->second.who;
  p.via_cookie = true;
  p.session = key;
  return p;
}

std::string Auth::create_session(const Principal& who) {
  std::string value = random_hex(32);
  const auto ttl = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(session_ttl_s_));
  std::lock_guard lock(mutex_);
  const auto now = Clock::now();
  std::erase_if(sessions_, [&](const auto& kv) { return now > kv.second.expires; });
  while (sessions_.size() >= max_sessions_) {
    auto first = std::min_element(sessions_.begin(), sessions_.end(), [](const auto& a, const auto& b) {
      return a.second.expires < b.second.expires;
    });
    sessions_.erase(first);
  }
  sessions_[sha256(value)] = Session{who, now + ttl};
  return value;
}

std::optional<std::string> Auth::drop_session_from_cookie_header(const std::string& cookie_header) {
  auto value = cookie_value(cookie_header);
  if (!value) return std::nullopt;
  const std::string key = sha256(*value);
  std::lock_guard lock(mutex_);
  if (sessions_.erase(key) == 0) return std::nullopt;
  return key;
}

std::vector<std::string> Auth::expire_sessions() {
  std::vector<std::string> expired;
  std::lock_guard lock(mutex_);
  const auto now = Clock::now();
  for (auto it = sessions_.begin(); it != sessions_.end();) {
    if (now > it->second.expires) {
      expired.push_back(it->first);
      it = sessions_.erase(it);
    } else {
      ++it;
    }
  }
  return expired;
}

bool Auth::blocked(const std::string& address) {
  std::lock_guard lock(mutex_);
  auto it = failures_.find(address);
  if (it == failures_.end()) return false;
  const auto cutoff = Clock::now() - std::chrono::minutes(1);
  std::erase_if(it->second, [&](auto t) { return t < cutoff; });
  return static_cast<int>(it->second.size()) >= failures_per_minute_;
}

void Auth::note_failure(const std::string& address) {
  std::lock_guard lock(mutex_);
  if (failures_.size() > 10000) failures_.clear();  // bounded memory under a flood of addresses
  auto& times = failures_[address];
  times.push_back(Clock::now());
  // Only the newest failures_per_minute matter to blocked(): never more per address.
  const auto keep = static_cast<std::size_t>(std::max(1, failures_per_minute_));
  if (times.size() > keep) times.erase(times.begin(), times.end() - static_cast<std::ptrdiff_t>(keep));
}

}  // namespace telerobot::server
