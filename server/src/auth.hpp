#pragma once
// Who is asking: bearer tokens (scripts), session cookies (browsers), and the per-address
// limiter on failed attempts. Thread safe.
#include <chrono>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace telerobot::server {

enum class Role { observer, operator_ };
const char* to_string(Role role) noexcept;

struct Principal {
  std::string identity;  // the lock belongs to this
  Role role = Role::observer;
  bool via_cookie = false;
  std::string session;  // via_cookie: the session's key (streams close with the session)
};

struct TokenEntry {
  std::string identity;
  Role role = Role::observer;
  std::string token;
};

class Auth {
 public:
  using Clock = std::chrono::steady_clock;

  // Tokens from the environment (TELEROBOT_OPERATOR_TOKEN, TELEROBOT_OBSERVER_TOKEN) and the
  // optional token file; without any operator token, one is made at random (generated_token()).
  // Throws Error(invalid) for a token shorter than kMinTokenLength: a short token could be
  // guessed, and failed-login limiting does not stand in for entropy.
  Auth(const std::filesystem::path& token_file, double session_ttl_s, int failures_per_minute,
       std::size_t max_sessions = 1000);
  static constexpr std::size_t kMinTokenLength = 16;

  // Constant time over every known token; nullopt when none matches.
  std::optional<Principal> check_token(const std::string& token) const;
  // A session cookie value from a Cookie header; nullopt when absent, unknown or expired.
  std::optional<Principal> check_cookie_header(const std::string& cookie_header);
  // A new session for `who`; returns the cookie value.
  // A new session for `who`; returns the cookie value. Beyond max_sessions the session
  // closest to expiry is dropped.
  std::string create_session(const Principal& who);
  // Logout: the dropped session's key (Principal::session), if there was one.
  std::optional<std::string> drop_session_from_cookie_header(const std::string& cookie_header);
  // Drops expired sessions; returns their keys.
  std::vector<std::string> expire_sessions();

  // Failed-attempt limiter, per remote address: only invalid credentials count, and only
  // invalid credentials are refused while an address is blocked.
  bool blocked(const std::string& address);
  void note_failure(const std::string& address);

  const std::optional<std::string>& generated_token() const { return generated_; }
  const std::string& console_token() const { return console_token_; }  // an operator token
  std::size_t token_count() const { return tokens_.size(); }

  static constexpr const char* kCookieName = "telerobot_session";

 private:
  struct Session {
    Principal who;
    Clock::time_point expires;
  };
  std::vector<TokenEntry> tokens_;
  std::vector<std::string> digests_;  // SHA-256 of each token, same order
  std::optional<std::string> generated_;
  std::string console_token_;
  double session_ttl_s_;
  int failures_per_minute_;
  std::size_t max_sessions_;

  mutable std::mutex mutex_;
  std::map<std::string, Session> sessions_;  // keyed by SHA-256 of the cookie value
  std::map<std::string, std::vector<Clock::time_point>> failures_;
};

std::string random_hex(std::size_t bytes);
std::string sha256(const std::string& text);

}  // namespace telerobot::server
